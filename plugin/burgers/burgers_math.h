/* lmpdem: the arithmetic bond style burgers and pair style burgers/contact share: the
   incremental Burger's update, small 3-vectors, and the rotation carrying stored vectors into
   a pair's new frame. Part of lmpdem, GPL-2.0-or-later. */

#ifndef LMPDEM_BURGERS_MATH_H
#define LMPDEM_BURGERS_MATH_H

#include <cmath>

namespace LAMMPS_NS {
namespace BurgersMath {

#if defined(__GNUC__)
#define LMPDEM_INLINE inline __attribute__((always_inline))
#else
#define LMPDEM_INLINE inline
#endif

// constants of the incremental Burger's update for one direction at one time step (T =
// double; bond style burgers also packs the constants of several bonds into lane vectors)
template <class T> struct BurgersStepT {
  T E, D, invC, BA, gA;    // E = 1 - B/A, 1/C, B/A, g/A with g = dt / (2 Ck)
  void set(double km, double cm, double kk, double ck, double dt)
  {
    const double g = dt / (2.0 * ck);
    const double A = 1.0 + kk * g;
    const double B = 1.0 - kk * g;
    const double C = g / A + 1.0 / km + dt / (2.0 * cm);
    D = g / A - 1.0 / km + dt / (2.0 * cm);
    E = 1.0 - B / A;
    invC = 1.0 / C;
    BA = B / A;
    gA = g / A;
  }
  // advance force f and Kelvin displacement uk by the displacement increment du:
  // f_new = (du + (1 - B/A) uk - D f) / C, uk_new = (B uk + g (f_new + f)) / A
  template <class U> LMPDEM_INLINE void advance(U du, U &f, U &uk) const
  {
    const U fnew = (du + E * uk - D * f) * invC;
    uk = BA * uk + gA * (fnew + f);
    f = fnew;
  }
  // the same in two halves, for a body in series with a slider or a gap (a contact): the
  // force the body would carry for the increment du, then the Kelvin update with the force
  // f_new it did carry (f_new = the trial force capped by the slider or the gap)
  inline double trial(double du, double f, double uk) const { return (du + E * uk - D * f) * invC; }
  inline void kelvin(double fnew, double &f, double &uk) const
  {
    uk = BA * uk + gA * (fnew + f);
    f = fnew;
  }
};
using BurgersStep = BurgersStepT<double>;


inline double dot3(const double *a, const double *b)
{
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

inline void cross3(const double *a, const double *b, double *c)
{
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}

// small 3-vectors of T: T = double (one pair), or a lane vector of several pairs (bond style
// burgers advances two bonds at once with the same code, burgers_lanes.h)
template <class T> struct Vec3 {
  T x, y, z;
};
using V3 = Vec3<double>;
LMPDEM_INLINE V3 load3(const double *p) { return {p[0], p[1], p[2]}; }
LMPDEM_INLINE void store3(double *p, const V3 &a)
{
  p[0] = a.x;
  p[1] = a.y;
  p[2] = a.z;
}
template <class T> LMPDEM_INLINE Vec3<T> operator+(const Vec3<T> &a, const Vec3<T> &b)
{
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
template <class T> LMPDEM_INLINE Vec3<T> operator-(const Vec3<T> &a, const Vec3<T> &b)
{
  return {a.x - b.x, a.y - b.y, a.z - b.z};
}
template <class T, class S> LMPDEM_INLINE Vec3<T> operator*(const Vec3<T> &a, S s)
{
  return {a.x * s, a.y * s, a.z * s};
}
template <class T> LMPDEM_INLINE T dot(const Vec3<T> &a, const Vec3<T> &b)
{
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
template <class T> LMPDEM_INLINE Vec3<T> cross(const Vec3<T> &a, const Vec3<T> &b)
{
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

// the rotation carrying a stored vector from the bond's previous frame into the new one, as
// one matrix M = P S R built once per bond and step and applied to the four stored vectors:
// R the minimal rotation taking the previous axis np onto n (R w = c w + k x w + k (k.w)/(1+c),
// k = np x n, c = np . n; the identity when the axis flipped), S the spin about n by the
// angle of cosine cs and sine sn (S w = cs w + sn n x w, for w normal to n) and P = I - n n^T,
// which removes any component along n left by round-off.
template <class T> struct FrameCarryT {
  Vec3<T> r0, r1, r2;    // rows of M
  // the rows of P S = cs (I - n n^T) + sn [n]x
  static LMPDEM_INLINE void spin(const Vec3<T> &n, T cs, T sn, Vec3<T> &p0, Vec3<T> &p1,
                                 Vec3<T> &p2)
  {
    const Vec3<T> cn = n * cs, sv = n * sn;
    p0 = {cs - cn.x * n.x, -cn.x * n.y - sv.z, -cn.x * n.z + sv.y};
    p1 = {-cn.y * n.x + sv.z, cs - cn.y * n.y, -cn.y * n.z - sv.x};
    p2 = {-cn.z * n.x - sv.y, -cn.z * n.y + sv.x, cs - cn.z * n.z};
  }
  // M = (P S) R for c = np . n > -0.999999 (the caller checks c)
  LMPDEM_INLINE void rotating(const Vec3<T> &np, const Vec3<T> &n, T c, const Vec3<T> &p0,
                              const Vec3<T> &p1, const Vec3<T> &p2)
  {
    const Vec3<T> k = cross(np, n);
    const Vec3<T> kk = k * (1.0 / (1.0 + c));
    const Vec3<T> q0 = {c + k.x * kk.x, -k.z + k.x * kk.y, k.y + k.x * kk.z};
    const Vec3<T> q1 = {k.z + k.y * kk.x, c + k.y * kk.y, -k.x + k.y * kk.z};
    const Vec3<T> q2 = {-k.y + k.z * kk.x, k.x + k.z * kk.y, c + k.z * kk.z};
    r0 = q0 * p0.x + q1 * p0.y + q2 * p0.z;
    r1 = q0 * p1.x + q1 * p1.y + q2 * p1.z;
    r2 = q0 * p2.x + q1 * p2.y + q2 * p2.z;
  }
  LMPDEM_INLINE Vec3<T> apply(const Vec3<T> &w) const
  {
    return {dot(r0, w), dot(r1, w), dot(r2, w)};
  }
};

// the axis cosine below which R is the identity (the axis flipped)
constexpr double FLIP_COS = -0.999999;

struct FrameCarry : FrameCarryT<double> {
  LMPDEM_INLINE void set(const V3 &np, const V3 &n, double cs, double sn)
  {
    V3 p0, p1, p2;
    spin(n, cs, sn, p0, p1, p2);
    const double c = dot(np, n);
    if (c > FLIP_COS) {
      rotating(np, n, c, p0, p1, p2);
    } else {
      r0 = p0;
      r1 = p1;
      r2 = p2;
    }
  }
};

// the spin angle below which cos_sin uses its Taylor polynomials
constexpr double TAYLOR_PHI = 4.0e-3;

// cos and sin from their Taylor polynomials, exact to round-off for |phi| < TAYLOR_PHI
template <class T> LMPDEM_INLINE void cos_sin_taylor(T phi, T &cs, T &sn)
{
  const T p2 = phi * phi;
  sn = phi * (1.0 - p2 * (1.0 / 6.0) * (1.0 - p2 * (1.0 / 20.0)));
  cs = 1.0 - p2 * 0.5 * (1.0 - p2 * (1.0 / 12.0) * (1.0 - p2 * (1.0 / 30.0)));
}

// cos and sin; the per-step spin angle is tiny, where the Taylor polynomials are exact to
// round-off (the first omitted terms are below 1e-18 relative for |phi| < 4e-3)
inline void cos_sin(double phi, double &cs, double &sn)
{
  if (fabs(phi) < TAYLOR_PHI) {
    cos_sin_taylor(phi, cs, sn);
  } else {
    cs = cos(phi);
    sn = sin(phi);
  }
}


}    // namespace BurgersMath
}    // namespace LAMMPS_NS

#endif
