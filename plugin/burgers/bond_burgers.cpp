/* lmpdem: bond style burgers. Part of lmpdem, GPL-2.0-or-later.

   Normal and shear directions each carry a Burger's body (Maxwell spring Km and dashpot Cm
   in series with a Kelvin spring Kk parallel to a dashpot Ck) advanced with the incremental
   central-difference (trapezoidal) update, plus a linear parallel bond (per-area stiffnesses
   over a disc of radius lambda*min(r1,r2), with bending and twisting moments). The bond
   breaks when the largest tensile or shear stress on the disc exceeds its strength.
   Conventions and formulas: docs/bond_burgers.md. */

#include "bond_burgers.h"
#include "burgers_lanes.h"
#include "burgers_math.h"
#include "fix_burgers_state.h"
#include "pair_burgers_contact.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "force.h"
#include "memory.h"
#include "modify.h"
#include "neighbor.h"
#include "update.h"
#include "utils.h"

#include <mpi.h>
#include <cmath>
#include <cstdlib>
#include <cstring>

using namespace LAMMPS_NS;
using namespace BurgersBond;
using namespace BurgersMath;
using BurgersLanes::choose;
using BurgersLanes::lfabs;
using BurgersLanes::lsqrt;

static const char *const COEFF_NAME[BondBurgers::NCOEFF] = {
    "Kmn", "Cmn", "Kkn", "Ckn", "Kms", "Cms", "Kks", "Cks",
    "pb_kn", "pb_ks", "sigma_c", "tau_c", "lambda"};
static const char *const COEFF_UNIT[BondBurgers::NCOEFF] = {
    "N/m", "N s/m", "N/m", "N s/m", "N/m", "N s/m", "N/m", "N s/m",
    "Pa/m", "Pa/m", "Pa", "Pa", "1"};
static const char *const STORE_ID = "BURGERS_STATE";
static const char *const STORE_STYLE = "burgers/state";

enum { KMN, CMN, KKN, CKN, KMS, CMS, KKS, CKS, PBKN, PBKS, SIGC, TAUC, LAMBDA };

namespace LAMMPS_NS {
// the constants of a bond type compute() uses (T = double), or those of the bonds advanced
// together, lane by lane (T = Lanes)
template <class T> struct BurgersTypeT {
  BurgersMath::BurgersStepT<T> n, s;    // Burger's bodies, normal and shear
  T lambda;                             // disc radius factor
  T pbkn, pbks;                         // parallel-bond stiffnesses per area
  T sigc, tauc;                         // strengths (0 = never breaks in that mode)
};
// everything compute() needs of one bond type, computed once per run (and when dt changes)
struct BurgersType : BurgersTypeT<double> {
  int pb;     // parallel bond present (pb_kn > 0 or pb_ks > 0)
  int brk;    // may break (sigma_c > 0 or tau_c > 0)
};
}    // namespace LAMMPS_NS

/* ---------------------------------------------------------------------- */

BondBurgers::BondBurgers(LAMMPS *lmp) :
    Bond(lmp), store(nullptr), contact(nullptr), tc_(nullptr), ntc_(0), tc_dt_(-1.0), lanes_(1)
{
  for (auto &c : coeff_) c = nullptr;
  partial_flag = 1;    // broken bonds get type 0
  writedata = 1;
  single_extra = NEXTRA;
  svector = new double[NEXTRA];
  for (int k = 0; k < NEXTRA; k++) svector[k] = 0.0;
}

BondBurgers::~BondBurgers()
{
  delete[] svector;
  svector = nullptr;
  delete[] tc_;
  if (allocated) {
    memory->destroy(setflag);
    for (auto &c : coeff_) memory->destroy(c);
  }
}

void BondBurgers::allocate()
{
  allocated = 1;
  const int np1 = atom->nbondtypes + 1;
  memory->create(setflag, np1, "bond:setflag");
  for (int i = 1; i < np1; i++) setflag[i] = 0;
  for (auto &c : coeff_) {
    memory->create(c, np1, "bond:burgers_coeff");
    for (int i = 0; i < np1; i++) c[i] = 0.0;
  }
}

/* ---------------------------------------------------------------------- */

void BondBurgers::settings(int narg, char **arg)
{
  if (narg > 0)
    error->all(FLERR, "Bond style burgers takes no arguments (got '{}'); its parameters go in "
               "bond_coeff", arg[0]);
}

void BondBurgers::coeff(int narg, char **arg)
{
  if (narg != NCOEFF + 1)
    error->all(FLERR,
               "Incorrect number of bond_coeff values for bond style burgers: expected bond type "
               "+ {} values (Kmn Cmn Kkn Ckn Kms Cms Kks Cks pb_kn pb_ks sigma_c tau_c lambda), "
               "got {}", static_cast<int>(NCOEFF), narg - 1);
  if (!allocated) allocate();

  int ilo, ihi;
  utils::bounds(FLERR, arg[0], 1, atom->nbondtypes, ilo, ihi, error);

  double v[NCOEFF];
  for (int k = 0; k < NCOEFF; k++) {
    v[k] = utils::numeric(FLERR, arg[k + 1], false, lmp);
    if (!std::isfinite(v[k]))
      error->all(FLERR, "Bond style burgers: coefficient {} = {} for bond type {} must be finite",
                 COEFF_NAME[k], arg[k + 1], arg[0]);
    bool ok;
    if (k <= CKS || k == LAMBDA) ok = v[k] > 0.0;    // Burger's K, C and lambda: > 0
    else ok = v[k] >= 0.0;                          // pb stiffnesses, strengths: >= 0
    if (!ok)
      error->all(FLERR, "Bond style burgers: coefficient {} = {} {} for bond type {} must be {}",
                 COEFF_NAME[k], arg[k + 1], COEFF_UNIT[k], arg[0],
                 (k <= CKS || k == LAMBDA) ? "> 0" : ">= 0");
  }

  int count = 0;
  for (int i = ilo; i <= ihi; i++) {
    for (int k = 0; k < NCOEFF; k++) coeff_[k][i] = v[k];
    setflag[i] = 1;
    count++;
  }
  tc_dt_ = -1.0;    // the per-type constants are stale
  if (count == 0) error->all(FLERR, "Incorrect args for bond coefficients: no bond type matched '{}'", arg[0]);
}

/* ---------------------------------------------------------------------- */

void BondBurgers::init_style()
{
  if (!atom->radius_flag || !atom->omega_flag || !atom->torque_flag)
    error->all(FLERR, "Bond style burgers requires per-atom radius, omega and torque "
               "(use atom_style bpm/sphere, or hybrid with sphere)");
  if (!comm->ghost_velocity)
    error->all(FLERR, "Bond style burgers requires ghost atoms to carry velocities: add "
               "'comm_modify vel yes'");
  if (update->whichflag == 2)
    error->all(FLERR, "Bond style burgers does not support energy minimization (its state "
               "advances with time steps)");
  if (force->special_lj[1] != 1.0 && comm->me == 0)
    error->warning(FLERR, "Bond style burgers: special_bonds lj 1-2 weight is not 1; the pair "
                   "style will not act between the spheres of a bond, broken or not");

  auto *fix = modify->get_fix_by_id(STORE_ID);
  if (!fix) fix = modify->add_fix(fmt::format("{} all {}", STORE_ID, STORE_STYLE));
  store = dynamic_cast<FixBurgersState *>(fix);
  if (!store)
    error->all(FLERR, "Bond style burgers: fix ID {} exists but is not its internal state store",
               STORE_ID);
  if (atom->bond_per_atom > store->maxbond)
    error->all(FLERR, "Bond style burgers: bonds per atom grew from {} to {} after the bond "
               "state was created; set extra/bond/per/atom large enough from the start",
               store->maxbond, atom->bond_per_atom);
  // with pair style burgers/contact a broken bond's Burger's body goes on as a contact
  contact = dynamic_cast<PairBurgersContact *>(force->pair_match("burgers/contact", 1, 0));
  set_type_constants(update->dt);
  lanes_ = lanes_available();
  if (comm->me == 0)
    utils::logmesg(lmp, "Bond style burgers: kernel lanes {}\n", lanes_);
}

// the widest lanes path of this build and CPU (4: AVX, 2, or 1: scalar only), at most what
// the environment variable LMPDEM_BURGERS_LANES asks for (tests compare the paths with it;
// all give the same bits)
int BondBurgers::lanes_available()
{
  int w = 1;
#ifdef LMPDEM_LANES
  w = 2;
#ifdef LMPDEM_LANES4
  if (__builtin_cpu_supports("avx")) w = 4;
#endif
#endif
  const char *env = getenv("LMPDEM_BURGERS_LANES");
  if (env && *env) {
    const int ask = atoi(env);
    if (ask != 1 && ask != 2 && ask != 4)
      error->all(FLERR, "LMPDEM_BURGERS_LANES = '{}': use 1, 2 or 4 (lanes of the bond kernel)",
                 env);
    if (ask < w) w = ask;
  }
  return w;
}

// the per-type constants of the step, for time step dt
void BondBurgers::set_type_constants(double dt)
{
  const int ntypes = atom->nbondtypes;
  if (ntypes + 1 > ntc_) {
    delete[] tc_;
    ntc_ = ntypes + 1;
    tc_ = new BurgersType[ntc_];
  }
  for (int t = 1; t <= ntypes; t++) {
    BurgersType &tp = tc_[t];
    tp.n.set(coeff_[KMN][t], coeff_[CMN][t], coeff_[KKN][t], coeff_[CKN][t], dt);
    tp.s.set(coeff_[KMS][t], coeff_[CMS][t], coeff_[KKS][t], coeff_[CKS][t], dt);
    tp.lambda = coeff_[LAMBDA][t];
    tp.pbkn = coeff_[PBKN][t];
    tp.pbks = coeff_[PBKS][t];
    tp.sigc = coeff_[SIGC][t];
    tp.tauc = coeff_[TAUC][t];
    tp.pb = (tp.pbkn > 0.0 || tp.pbks > 0.0) ? 1 : 0;
    tp.brk = (tp.sigc > 0.0 || tp.tauc > 0.0) ? 1 : 0;
  }
  tc_dt_ = dt;
}

double BondBurgers::equilibrium_distance(int /*type*/)
{
  // the bond has no rest length of its own (it works on increments); report none
  return 0.0;
}

/* ---------------------------------------------------------------------- */

double BondBurgers::bond_energy(int type, const double *s, double area, double inertia) const
{
  double e = 0.5 * s[FNB] * s[FNB] / coeff_[KMN][type] +
      0.5 * coeff_[KKN][type] * s[UKN] * s[UKN] +
      0.5 * dot3(s + FSB, s + FSB) / coeff_[KMS][type] +
      0.5 * coeff_[KKS][type] * dot3(s + UKS, s + UKS);
  const double kn = coeff_[PBKN][type], ks = coeff_[PBKS][type];
  if (kn > 0.0) e += 0.5 * s[FNP] * s[FNP] / (kn * area) + 0.5 * dot3(s + MB, s + MB) / (kn * inertia);
  if (ks > 0.0)
    e += 0.5 * dot3(s + FSP, s + FSP) / (ks * area) + 0.5 * s[MT] * s[MT] / (ks * 2.0 * inertia);
  return e;
}

/* ----------------------------------------------------------------------
   the arithmetic of one bond-step, templated on T: double for one bond, Lanes for two bonds
   side by side (burgers_lanes.h). Both paths run these same functions, so they give the same
   bits; compute() chooses the path, the checks and the side effects.
------------------------------------------------------------------------- */

namespace {

// the state of one record (BurgersBond layout) as values
template <class T> struct BondState {
  T rprev, fnb, ukn, fnp, mt;
  Vec3<T> nprev, fsb, uks, fsp, mb;
};

// the bond's geometry this step: axis, disc, lever arms
template <class T> struct Geometry {
  Vec3<T> n;
  T R, area, inertia, la, lb;
};

template <class T>
LMPDEM_INLINE Geometry<T> geometry(const Vec3<T> &del, T r, T rada, T radb, T lambda)
{
  Geometry<T> g;
  g.n = del * (1.0 / r);
  g.R = lambda * choose(rada < radb, rada, radb);
  g.area = M_PI * g.R * g.R;
  g.inertia = 0.25 * M_PI * g.R * g.R * g.R * g.R;    // I; J = 2 I
  g.la = r * rada / (rada + radb);
  g.lb = r - g.la;
  return g;
}

// steps 2-4 of a bond-step, after the carry of the stored vectors into the new frame (step 1):
// increments over the step (normal: approach > 0; shear at the contact point; relative
// rotation), Burger's bodies, parallel bond (pb: the type has one). Returns the increments
// for the large-step check.
template <class T>
LMPDEM_INLINE void advance_state(const BurgersTypeT<T> &tp, bool pb, double dt,
                                 const Geometry<T> &g, T r, const Vec3<T> &wa, const Vec3<T> &wb,
                                 T wan, T wbn, const Vec3<T> &dv, BondState<T> &st, T &dun,
                                 Vec3<T> &dus)
{
  const Vec3<T> &n = g.n;
  dun = st.rprev - r;
  const Vec3<T> wxn = cross(wa * g.la + wb * g.lb, n);
  const Vec3<T> vrel = dv - wxn;
  const T vn = dot(vrel, n);
  dus = (vrel - n * vn) * dt;

  tp.n.advance(dun, st.fnb, st.ukn);
  tp.s.advance(dus.x, st.fsb.x, st.uks.x);
  tp.s.advance(dus.y, st.fsb.y, st.uks.y);
  tp.s.advance(dus.z, st.fsb.z, st.uks.z);

  if (pb) {
    const Vec3<T> dth = (wa - wb) * dt;
    const T dtt = (wan - wbn) * dt;
    const T kna = tp.pbkn * g.area, ksa = tp.pbks * g.area;
    const T kni = tp.pbkn * g.inertia, ksj = tp.pbks * 2.0 * g.inertia;
    st.fnp += kna * dun;
    st.fsp = st.fsp + dus * ksa;
    st.mb = st.mb + (dth - n * dtt) * kni;
    st.mt += ksj * dtt;
  }
  st.rprev = r;
  st.nprev = n;
}

// step 5: the disc's stresses, sigma = -F_n/A + |M_b| R/I, tau = |F_s|/A + |M_t| R/J,
// with R/I = 4/(A R), J = 2 I
template <class T>
LMPDEM_INLINE void stresses(const Geometry<T> &g, const BondState<T> &st, T &sig, T &tau)
{
  const T q = 1.0 / (g.area * g.R);
  const T iarea = q * g.R;
  const Vec3<T> fs = st.fsb + st.fsp;
  sig = -(st.fnb + st.fnp) * iarea + lsqrt(dot(st.mb, st.mb)) * (4.0 * q);
  tau = lsqrt(dot(fs, fs)) * iarea + lfabs(st.mt) * (2.0 * q);
}

// the sum the finiteness check looks at
template <class T> LMPDEM_INLINE T finite_probe(const BondState<T> &st)
{
  return st.fnb + st.fnp + st.fsb.x + st.fsb.y + st.fsb.z + st.mb.x + st.mt;
}

// forces and torques: on a, normal push along n, shear opposite the resistance vector
template <class T> struct BondForces {
  Vec3<T> fa, ta, tb;    // force on a (b gets -fa), torques on a and b
};
template <class T>
LMPDEM_INLINE BondForces<T> bond_forces(const Geometry<T> &g, const BondState<T> &st)
{
  const Vec3<T> &n = g.n;
  const Vec3<T> fsv = st.fsb + st.fsp;
  BondForces<T> out;
  out.fa = n * (st.fnb + st.fnp) - fsv;
  const Vec3<T> nxf = cross(n, fsv);
  const Vec3<T> ma = st.mb + n * st.mt;
  out.ta = nxf * g.la - ma;
  out.tb = nxf * g.lb + ma;
  return out;
}

// one record in the blocked working copy: field k at s[k * BLOCK] (fix_burgers_state.h)
constexpr int BL = BurgersBond::BLOCK;
LMPDEM_INLINE V3 load3b(const double *s) { return {s[0], s[BL], s[2 * BL]}; }
LMPDEM_INLINE void store3b(double *s, const V3 &a)
{
  s[0] = a.x;
  s[BL] = a.y;
  s[2 * BL] = a.z;
}

LMPDEM_INLINE void load_state(const double *s, BondState<double> &st)
{
  st.rprev = s[RPREV * BL];
  st.nprev = load3b(s + NPREV * BL);
  st.fnb = s[FNB * BL];
  st.ukn = s[UKN * BL];
  st.fsb = load3b(s + FSB * BL);
  st.uks = load3b(s + UKS * BL);
  st.fnp = s[FNP * BL];
  st.fsp = load3b(s + FSP * BL);
  st.mb = load3b(s + MB * BL);
  st.mt = s[MT * BL];
}

LMPDEM_INLINE void store_state(double *s, const BondState<double> &st)
{
  s[RPREV * BL] = st.rprev;
  store3b(s + NPREV * BL, st.nprev);
  s[FNB * BL] = st.fnb;
  s[UKN * BL] = st.ukn;
  store3b(s + FSB * BL, st.fsb);
  store3b(s + UKS * BL, st.uks);
  s[FNP * BL] = st.fnp;
  store3b(s + FSP * BL, st.fsp);
  store3b(s + MB * BL, st.mb);
  s[MT * BL] = st.mt;
}

LMPDEM_INLINE void add3(double *p, const V3 &a) { store3(p, load3(p) + a); }
LMPDEM_INLINE void sub3(double *p, const V3 &a) { store3(p, load3(p) - a); }

#ifdef LMPDEM_LANES
using BurgersLanes::LaneT;
using BurgersLanes::lanes_of;
// the lambdas of the lanes path must be inlined (into the AVX function, for four lanes)
#define LMPDEM_LAMBDA __attribute__((always_inline))

// bond-list entries nb ... nb + W - 1 side by side, when all are plain: active, of types with
// the same parts (parallel bond, breakage), spin in the Taylor range, axis not flipped, no
// large step, finite forces, no break. Otherwise nothing is written and false returned (the
// caller takes them through narrower lanes or bond_step(), which does what these would not).
template <int W>
LMPDEM_INLINE bool lanes_step(const BondBurgers::Kernel &k, int nb)
{
  using L = typename LaneT<W>::V;
  using M = typename LaneT<W>::M;
  using L3 = Vec3<L>;
  static_assert(W <= BurgersBond::BLOCK && BurgersBond::BLOCK % W == 0, "lanes within a block");
  const BurgersType *p[W];
  const BurgersBondRef *q[W];
  for (int l = 0; l < W; l++) {
    const int t = k.bondlist[nb + l][2];
    if (t <= 0) return false;
    p[l] = k.tc + t;
    q[l] = k.bref + nb + l;
  }
  // field f of the W records (nb is a multiple of W): W consecutive doubles at s + f * BLOCK
  double *const __restrict s = BurgersBond::at(k.bstate, nb);
  const int pb = p[0]->pb, brk = p[0]->brk;
  for (int l = 0; l < W; l++)
    if (s[STATUS * BL + l] != 1.0 || p[l]->pb != pb || p[l]->brk != brk) return false;
  const double dt = k.dt;

  // lane vectors of a per-bond value, of a per-atom triple (atom a or b), of a record field
  auto bonds = [&](auto get) LMPDEM_LAMBDA { return lanes_of<W>(get); };
  auto atoms3 = [&](const double *arr, bool b) LMPDEM_LAMBDA {
    auto at = [&](int d) LMPDEM_LAMBDA {
      return bonds([&](int l) LMPDEM_LAMBDA { return arr[3 * (b ? q[l]->ib : q[l]->ia) + d]; });
    };
    return L3{at(0), at(1), at(2)};
  };
  auto rec = [&](int f) LMPDEM_LAMBDA {
    L v;
    memcpy(&v, s + f * BL, sizeof(L));
    return v;
  };
  auto rec3 = [&](int f) LMPDEM_LAMBDA { return L3{rec(f), rec(f + 1), rec(f + 2)}; };

  // the type constants lane by lane, or one broadcast when all bonds are of one type
  bool uniform = true;
  for (int l = 1; l < W; l++) uniform = uniform && p[l] == p[0];
  auto con = [&](auto get) LMPDEM_LAMBDA {
    if (uniform) {
      const double v0 = get(0);
      return lanes_of<W>([&](int) LMPDEM_LAMBDA { return v0; });
    }
    return bonds(get);
  };
  BurgersTypeT<L> tp;
  tp.n.E = con([&](int l) LMPDEM_LAMBDA { return p[l]->n.E; });
  tp.n.D = con([&](int l) LMPDEM_LAMBDA { return p[l]->n.D; });
  tp.n.invC = con([&](int l) LMPDEM_LAMBDA { return p[l]->n.invC; });
  tp.n.BA = con([&](int l) LMPDEM_LAMBDA { return p[l]->n.BA; });
  tp.n.gA = con([&](int l) LMPDEM_LAMBDA { return p[l]->n.gA; });
  tp.s.E = con([&](int l) LMPDEM_LAMBDA { return p[l]->s.E; });
  tp.s.D = con([&](int l) LMPDEM_LAMBDA { return p[l]->s.D; });
  tp.s.invC = con([&](int l) LMPDEM_LAMBDA { return p[l]->s.invC; });
  tp.s.BA = con([&](int l) LMPDEM_LAMBDA { return p[l]->s.BA; });
  tp.s.gA = con([&](int l) LMPDEM_LAMBDA { return p[l]->s.gA; });
  tp.lambda = con([&](int l) LMPDEM_LAMBDA { return p[l]->lambda; });
  tp.pbkn = con([&](int l) LMPDEM_LAMBDA { return p[l]->pbkn; });
  tp.pbks = con([&](int l) LMPDEM_LAMBDA { return p[l]->pbks; });
  tp.sigc = con([&](int l) LMPDEM_LAMBDA { return p[l]->sigc; });
  tp.tauc = con([&](int l) LMPDEM_LAMBDA { return p[l]->tauc; });

  const L3 del = atoms3(k.x, false) - atoms3(k.x, true);
  const L r = BurgersLanes::lsqrt(dot(del, del));
  if (BurgersLanes::any(r <= 0.0)) return false;
  const L rada = bonds([&](int l) LMPDEM_LAMBDA { return k.radius[q[l]->ia]; });
  const L radb = bonds([&](int l) LMPDEM_LAMBDA { return k.radius[q[l]->ib]; });
  const Geometry<L> g = geometry(del, r, rada, radb, tp.lambda);
  const L3 &n = g.n;

  BondState<L> st;
  st.rprev = rec(RPREV);
  st.nprev = rec3(NPREV);
  st.fnb = rec(FNB);
  st.ukn = rec(UKN);
  st.fsb = rec3(FSB);
  st.uks = rec3(UKS);
  st.fnp = rec(FNP);
  st.fsp = rec3(FSP);
  st.mb = rec3(MB);
  st.mt = rec(MT);

  // 1. carry the stored vectors into the bond's new frame
  const L3 wa = atoms3(k.omega, false), wb = atoms3(k.omega, true);
  const L wan = dot(wa, n), wbn = dot(wb, n);
  const L phi = 0.5 * (wan + wbn) * dt;
  const L c = dot(st.nprev, n);
  if (!BurgersLanes::all((BurgersLanes::lfabs(phi) < TAYLOR_PHI) & (c > FLIP_COS))) return false;
  L cs, sn;
  cos_sin_taylor(phi, cs, sn);
  FrameCarryT<L> fc;
  {
    L3 r0, r1, r2;
    FrameCarryT<L>::spin(n, cs, sn, r0, r1, r2);
    fc.rotating(st.nprev, n, c, r0, r1, r2);
  }
  st.fsb = fc.apply(st.fsb);
  st.uks = fc.apply(st.uks);
  if (pb) {
    st.fsp = fc.apply(st.fsp);
    st.mb = fc.apply(st.mb);
  }

  // 2.-4. increments, Burger's bodies, parallel bond
  L dun;
  L3 dus;
  const L3 dv = atoms3(k.v, false) - atoms3(k.v, true);
  advance_state<L>(tp, pb, dt, g, r, wa, wb, wan, wbn, dv, st, dun, dus);

  // the checks of bond_step(): large step, finite forces, breakage (5.)
  M bad = (BurgersLanes::lfabs(dun) > 0.5 * r) | (dot(dus, dus) > 0.25 * r * r);
  const L probe = finite_probe(st);
  bad |= ~(probe - probe == 0.0);
  if (brk) {
    L sig, tau;
    stresses(g, st, sig, tau);
    bad |= ((tp.sigc > 0.0) & (sig > tp.sigc)) | ((tp.tauc > 0.0) & (tau > tp.tauc));
  }
  if (BurgersLanes::any(bad)) return false;

  const BondForces<L> fo = bond_forces(g, st);
  const int nlocal = k.nlocal;
  auto lane = [](const L3 &a, int l) LMPDEM_LAMBDA { return V3{a.x[l], a.y[l], a.z[l]}; };
  auto put = [&](int f, const L &v) LMPDEM_LAMBDA { memcpy(s + f * BL, &v, sizeof(L)); };
  auto put3 = [&](int f, const L3 &v) LMPDEM_LAMBDA {
    put(f, v.x);
    put(f + 1, v.y);
    put(f + 2, v.z);
  };
  put(RPREV, st.rprev);
  put3(NPREV, st.nprev);
  put(FNB, st.fnb);
  put(UKN, st.ukn);
  put3(FSB, st.fsb);
  put3(UKS, st.uks);
  put(FNP, st.fnp);
  put3(FSP, st.fsp);
  put3(MB, st.mb);
  put(MT, st.mt);
  for (int l = 0; l < W; l++) {    // lane 0 first: the order of additions of bond_step()
    const int ia = q[l]->ia, ib = q[l]->ib;
    const V3 fa = lane(fo.fa, l);
    if (k.newton_bond || ia < nlocal) {
      add3(k.f + 3 * ia, fa);
      add3(k.torque + 3 * ia, lane(fo.ta, l));
    }
    if (k.newton_bond || ib < nlocal) {
      sub3(k.f + 3 * ib, fa);
      add3(k.torque + 3 * ib, lane(fo.tb, l));
    }
  }
  return true;
}

bool pair_step(const BondBurgers::Kernel &k, int nb) { return lanes_step<2>(k, nb); }

// the block of records nb ... nb + BLOCK - 1 (nb a multiple of BLOCK) into the cache ahead of
// its use: the records are streamed in order, but the first touch of each one stalled the
// kernel
constexpr int PREFETCH_AHEAD = 16;
LMPDEM_INLINE void prefetch_block(const BondBurgers::Kernel &k, int nb, int nbondlist)
{
  if (nb + BurgersBond::BLOCK > nbondlist) return;
  const char *p = reinterpret_cast<const char *>(BurgersBond::at(k.bstate, nb));
  for (int b = 0; b < BurgersBond::BLOCK * NB * 8; b += 64) __builtin_prefetch(p + b, 1);
}
#ifdef LMPDEM_LANES4
__attribute__((target("avx"))) bool quad_step(const BondBurgers::Kernel &k, int nb)
{
  return lanes_step<4>(k, nb);
}
#endif
#endif

}    // namespace

/* ---------------------------------------------------------------------- */

void BondBurgers::compute(int eflag, int vflag)
{
  ev_init(eflag, vflag);

  // the per-bond working copy, in bond-list order; rebuilt only when the bond list was
  // rebuilt (or at the first call of a run)
  store->ensure_current();

  const int nbondlist = neighbor->nbondlist;
  if (nbondlist == 0) return;
  const double dt = update->dt;
  if (dt != tc_dt_) set_type_constants(dt);    // fix dt/reset, or coefficients changed

  Kernel k;
  // per-atom arrays as flat xyz triples (LAMMPS allocates them contiguously)
  k.x = atom->x[0];
  k.v = atom->v[0];
  k.omega = atom->omega[0];
  k.f = atom->f[0];
  k.torque = atom->torque[0];
  k.radius = atom->radius;
  k.nlocal = atom->nlocal;
  k.newton_bond = force->newton_bond;
  k.bondlist = neighbor->bondlist;
  k.advance = !update->setupflag;
  k.bstate = store->bstate;
  k.bref = store->bref;
  k.dt = dt;
  k.eflag = eflag;
  k.tc = tc_;

#ifdef LMPDEM_LANES
  // four (AVX) or two bonds at a time where all are plain (active, no break, no error, small
  // spin): the lanes paths; the bonds of a group that is not go through narrower lanes or the
  // one-bond path, in bond-list order
  if (k.advance && !evflag && lanes_ >= 2) {
    auto pair = [&](int b) {
      if (!pair_step(k, b)) {
        bond_step(k, b);
        bond_step(k, b + 1);
      }
    };
    int nb = 0;
#ifdef LMPDEM_LANES4
    if (lanes_ >= 4)
      for (; nb + 3 < nbondlist; nb += 4) {
        prefetch_block(k, nb + PREFETCH_AHEAD, nbondlist);
        if (!quad_step(k, nb)) {
          pair(nb);
          pair(nb + 2);
        }
      }
#endif
    for (; nb + 1 < nbondlist; nb += 2) pair(nb);
    if (nb < nbondlist) bond_step(k, nb);
    return;
  }
#endif
  for (int nb = 0; nb < nbondlist; nb++) bond_step(k, nb);
}

// one bond-step of bond-list entry nb: the reference path, and the one for every bond the
// lanes path leaves (fresh, broken or breaking bonds, errors, the setup, energy and virial)
void BondBurgers::bond_step(const Kernel &k, int nb)
{
  int *const entry = k.bondlist[nb];
  const int type = entry[2];
  if (type <= 0) return;
  const BurgersType &tp = tc_[type];
  const BurgersBondRef &ref = k.bref[nb];
  const int ia = ref.ia, ib = ref.ib;    // a = lower atom ID: same arithmetic on every rank
  // the record in the blocked working copy: field f at s[f * BL]
  double *const __restrict s = BurgersBond::at(k.bstate, nb);
  const double dt = k.dt;
  const int nlocal = k.nlocal;
  const double *const __restrict x = k.x;
  const double *const __restrict v = k.v;
  const double *const __restrict omega = k.omega;

  const V3 del = load3(x + 3 * ia) - load3(x + 3 * ib);
  const double r = sqrt(dot(del, del));
  if (r <= 0.0) error->one(FLERR, "Bond style burgers: atoms {} and {} coincide", ref.ta, ref.tb);
  const double rada = k.radius[ia], radb = k.radius[ib];
  const Geometry<double> g = geometry(del, r, rada, radb, tp.lambda);
  const V3 &n = g.n;

  const double status = s[STATUS * BL];
  if (status == 0.0) {
    // fresh bond (or the bond list changed under its slot): start from zero load
    BurgersBond::zero(k.bstate, nb);
    s[STATUS * BL] = 1.0;
    s[RPREV * BL] = r;
    store3b(s + NPREV * BL, n);
  } else if (status == 2.0) {
    entry[2] = 0;
    return;
  }
  // the state in registers: Burger's normal force and Kelvin displacement, shear force
  // and Kelvin displacement vectors, parallel-bond forces and moments
  BondState<double> st;
  load_state(s, st);

  if (status != 0.0 && k.advance) {
    const V3 wa = load3(omega + 3 * ia), wb = load3(omega + 3 * ib);
    // 1. carry the stored vectors into the bond's new frame
    const double wan = dot(wa, n), wbn = dot(wb, n);
    double cs, sn;
    cos_sin(0.5 * (wan + wbn) * dt, cs, sn);
    FrameCarry fc;
    fc.set(st.nprev, n, cs, sn);
    st.fsb = fc.apply(st.fsb);
    st.uks = fc.apply(st.uks);
    if (tp.pb) {    // without a parallel bond its forces and moments stay zero
      st.fsp = fc.apply(st.fsp);
      st.mb = fc.apply(st.mb);
    }

    // 2.-4. increments, Burger's bodies, parallel bond
    double dun;
    V3 dus;
    const V3 dv = load3(v + 3 * ia) - load3(v + 3 * ib);
    advance_state<double>(tp, tp.pb, dt, g, r, wa, wb, wan, wbn, dv, st, dun, dus);

    if (fabs(dun) > 0.5 * r || dot(dus, dus) > 0.25 * r * r)
      error->one(FLERR, "Bond style burgers: bond {}-{} changed by more than half its length "
                 "in one step (step {}); the time step {} s is too large for this bond's "
                 "stiffness (see lmpdem.plugin.burgers_critical_timestep_s)",
                 ref.ta, ref.tb, update->ntimestep, dt);

    store_state(s, st);
    if (!std::isfinite(finite_probe(st)))
      error->one(FLERR, "Bond style burgers: force of bond {}-{} is not finite at step {}; "
                 "the time step {} s is too large for this bond's stiffness (see "
                 "lmpdem.plugin.burgers_critical_timestep_s)", ref.ta, ref.tb,
                 update->ntimestep, dt);

    // 5. breakage on the whole bond's forces and moments
    if (tp.brk) {
      double sig, tau;
      stresses(g, st, sig, tau);
      if ((tp.sigc > 0.0 && sig > tp.sigc) || (tp.tauc > 0.0 && tau > tp.tauc)) {
        s[STATUS * BL] = 2.0;
        entry[2] = 0;
        break_in_lists(ref);
        // write through: a rebuilt bond list may leave the broken bond out
        if (ia < nlocal) store->gather_atom(ia);
        if (ib < nlocal) store->gather_atom(ib);
        if (ia < nlocal) store->nbroken += 1.0;    // counted once, by the lower ID's owner
        // with pair style burgers/contact the Burger's body goes on as a contact from this
        // step on: it acts now with the force the contact carries (no step without force)
        double fsc[3], rec[NB];
        BurgersBond::get(k.bstate, nb, rec);
        if (!contact || !contact->take_broken_bond(ia, ib, rec, r, st.fnb, fsc)) return;
        st.fsb = load3(fsc);
        st.fnp = st.mt = 0.0;
        st.fsp = st.mb = V3{0.0, 0.0, 0.0};
      }
    }
  }

  const BondForces<double> fo = bond_forces(g, st);
  if (k.newton_bond || ia < nlocal) {
    add3(k.f + 3 * ia, fo.fa);
    add3(k.torque + 3 * ia, fo.ta);
  }
  if (k.newton_bond || ib < nlocal) {
    sub3(k.f + 3 * ib, fo.fa);
    add3(k.torque + 3 * ib, fo.tb);
  }

  if (evflag) {
    double e = 0.0;
    if (k.eflag) {
      double rec[NB];
      BurgersBond::get(k.bstate, nb, rec);
      e = bond_energy(type, rec, g.area, g.inertia);
    }
    ev_tally_xyz(ia, ib, nlocal, k.newton_bond, e, fo.fa.x, fo.fa.y, fo.fa.z, del.x, del.y,
                 del.z);
  }
}


// a bond broke: give it type 0 in the bond lists of its owned atoms
void BondBurgers::break_in_lists(const BurgersBondRef &ref)
{
  const int nlocal = atom->nlocal;
  for (int end = 0; end < 2; end++) {
    const int i = end ? ref.ib : ref.ia;
    if (i >= nlocal) continue;
    const tagint partner = end ? ref.ta : ref.tb;
    for (int m = 0; m < atom->num_bond[i]; m++)
      if (atom->bond_atom[i][m] == partner) atom->bond_type[i][m] = 0;
  }
}

/* ---------------------------------------------------------------------- */

double BondBurgers::single(int type, double rsq, int i, int j, double &fforce)
{
  fforce = 0.0;
  for (int k = 0; k < NEXTRA; k++) svector[k] = 0.0;
  if (!store || type <= 0 || i < 0 || j < 0) return 0.0;
  const int nall = atom->nlocal + atom->nghost;
  if (i >= nall || j >= nall) return 0.0;
  const tagint *tag = atom->tag;
  int ia = i, ib = j;
  if (tag[ib] < tag[ia]) std::swap(ia, ib);
  if (tag[ia] == tag[ib]) return 0.0;
  const int nlocal = atom->nlocal;
  double slot[BurgersSlot::NS];
  bool found = (ia < nlocal) && store->lookup(ia, tag[ib], slot);
  if (!found && ib < nlocal) found = store->lookup(ib, tag[ia], slot);
  if (!found) return 0.0;
  const double *s = slot + 1;    // the working-copy layout (BurgersBond)
  if (s[STATUS] == 2.0) {
    svector[15] = 1.0;
    return 0.0;
  }
  if (s[STATUS] != 1.0) return 0.0;

  const double rada = atom->radius[ia], radb = atom->radius[ib];
  const double R = coeff_[LAMBDA][type] * ((rada < radb) ? rada : radb);
  const double area = M_PI * R * R;
  const double inertia = 0.25 * M_PI * R * R * R * R;
  const double r = sqrt(rsq);

  const double fn = s[FNB] + s[FNP];
  double fs[3];
  for (int d = 0; d < 3; d++) fs[d] = s[FSB + d] + s[FSP + d];
  const double fsm = sqrt(dot3(fs, fs));
  const double mb = sqrt(dot3(s + MB, s + MB));
  fforce = (r > 0.0) ? fn / r : 0.0;

  svector[0] = fn;
  svector[1] = fsm;
  svector[2] = s[FNB];
  svector[3] = s[FNP];
  svector[4] = sqrt(dot3(s + FSB, s + FSB));
  svector[5] = sqrt(dot3(s + FSP, s + FSP));
  svector[6] = fs[0];
  svector[7] = fs[1];
  svector[8] = fs[2];
  svector[9] = s[UKN];
  svector[10] = sqrt(dot3(s + UKS, s + UKS));
  svector[11] = mb;
  svector[12] = s[MT];
  svector[13] = -fn / area + mb * R / inertia;
  svector[14] = fsm / area + fabs(s[MT]) * R / (2.0 * inertia);
  svector[15] = 0.0;
  return bond_energy(type, s, area, inertia);
}

/* ---------------------------------------------------------------------- */

void BondBurgers::write_restart(FILE *fp)
{
  const int np1 = atom->nbondtypes + 1;
  for (auto &c : coeff_) fwrite(&c[1], sizeof(double), np1 - 1, fp);
}

void BondBurgers::read_restart(FILE *fp)
{
  allocate();
  const int nt = atom->nbondtypes;
  for (auto &c : coeff_) {
    if (comm->me == 0) utils::sfread(FLERR, &c[1], sizeof(double), nt, fp, nullptr, error);
    MPI_Bcast(&c[1], nt, MPI_DOUBLE, 0, world);
  }
  for (int i = 1; i <= nt; i++) setflag[i] = 1;
}

void BondBurgers::write_data(FILE *fp)
{
  for (int i = 1; i <= atom->nbondtypes; i++) {
    fprintf(fp, "%d", i);
    for (auto &c : coeff_) fprintf(fp, " %.17g", c[i]);
    fprintf(fp, "\n");
  }
}

double BondBurgers::memory_usage()
{
  return Bond::memory_usage() + NCOEFF * (atom->nbondtypes + 1) * sizeof(double);
}
