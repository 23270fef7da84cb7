/* lmpdem: lane vectors for bond style burgers, which advances two or four bonds at once with
   the same templated arithmetic as one (T = double, or a vector of W doubles). Part of
   lmpdem, GPL-2.0-or-later.

   The vectors are GCC/Clang vector extensions: two lanes (SSE2 on every x86-64, NEON on
   aarch64; lowered to scalar code elsewhere) need no flag at all; four lanes are compiled,
   on x86-64 only, into one function marked target("avx") that compute() calls only when the
   CPU reports AVX (__builtin_cpu_supports), so the plugin's flags stay portable and the
   binary runs on any x86-64. AVX is used without FMA: each lane goes through exactly the IEEE
   operations of the scalar code, in the same order (+, -, *, / and sqrt are correctly rounded
   in all of them), so every path gives the same bits. A build with -DLMPDEM_NO_LANES (or a
   compiler without the extensions) has the scalar path only. */

#ifndef LMPDEM_BURGERS_LANES_H
#define LMPDEM_BURGERS_LANES_H

#include <cmath>

namespace LAMMPS_NS {
namespace BurgersLanes {
// the scalar forms the templated arithmetic calls with T = double
inline double lsqrt(double a) { return sqrt(a); }
inline double lfabs(double a) { return fabs(a); }
inline double choose(bool m, double a, double b) { return m ? a : b; }
}    // namespace BurgersLanes
}    // namespace LAMMPS_NS

#if (defined(__GNUC__) || defined(__clang__)) && !defined(LMPDEM_NO_LANES)
#define LMPDEM_LANES 2
#if defined(__x86_64__)
#define LMPDEM_LANES4 1
#endif
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#define LMPDEM_LANE_INLINE inline __attribute__((always_inline))
// the four-lane values never cross a call (everything is inlined into one function)
#pragma GCC diagnostic ignored "-Wpsabi"

namespace LAMMPS_NS {
namespace BurgersLanes {

typedef double L2 __attribute__((vector_size(16)));
typedef long long M2 __attribute__((vector_size(16)));    // a true lane has all bits set

// the vector and mask types of W lanes
template <int W> struct LaneT;
template <> struct LaneT<2> {
  typedef L2 V;
  typedef M2 M;
};

// a vector of W lanes from get(0) ... get(W - 1)
template <int W, class F> LMPDEM_LANE_INLINE typename LaneT<W>::V lanes_of(F get)
{
  if constexpr (W == 2) return typename LaneT<W>::V{get(0), get(1)};
  else return typename LaneT<W>::V{get(0), get(1), get(2), get(3)};
}

LMPDEM_LANE_INLINE L2 lsqrt(L2 a)
{
#if defined(__SSE2__)
  return _mm_sqrt_pd(a);
#else
  return L2{std::sqrt(a[0]), std::sqrt(a[1])};
#endif
}
LMPDEM_LANE_INLINE L2 lfabs(L2 a)
{
  return (L2) ((M2) a & M2{0x7fffffffffffffffLL, 0x7fffffffffffffffLL});
}
// m ? a : b lane by lane
LMPDEM_LANE_INLINE L2 choose(M2 m, L2 a, L2 b) { return (L2) (((M2) a & m) | ((M2) b & ~m)); }
LMPDEM_LANE_INLINE bool any(M2 m) { return (m[0] | m[1]) != 0; }
LMPDEM_LANE_INLINE bool all(M2 m) { return (m[0] & m[1]) != 0; }

#if defined(LMPDEM_LANES4)
typedef double L4 __attribute__((vector_size(32)));
typedef long long M4 __attribute__((vector_size(32)));
template <> struct LaneT<4> {
  typedef L4 V;
  typedef M4 M;
};
// generic vector code (no intrinsics, no target attribute): it is only ever inlined into the
// target("avx") function, where the compiler emits AVX for it
LMPDEM_LANE_INLINE L4 lsqrt(L4 a)
{
  const L2 lo = lsqrt(L2{a[0], a[1]}), hi = lsqrt(L2{a[2], a[3]});
  return L4{lo[0], lo[1], hi[0], hi[1]};
}
LMPDEM_LANE_INLINE L4 lfabs(L4 a)
{
  const long long m = 0x7fffffffffffffffLL;
  return (L4) ((M4) a & M4{m, m, m, m});
}
LMPDEM_LANE_INLINE L4 choose(M4 m, L4 a, L4 b) { return (L4) (((M4) a & m) | ((M4) b & ~m)); }
LMPDEM_LANE_INLINE bool any(M4 m) { return (m[0] | m[1] | m[2] | m[3]) != 0; }
LMPDEM_LANE_INLINE bool all(M4 m) { return (m[0] & m[1] & m[2] & m[3]) != 0; }
#endif

}    // namespace BurgersLanes
}    // namespace LAMMPS_NS
#endif

#endif
