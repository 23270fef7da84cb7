/* lmpdem: bond style burgers. Part of lmpdem, GPL-2.0-or-later.

   Normal and shear directions each carry a Burger's body (Maxwell spring Km and dashpot Cm
   in series with a Kelvin spring Kk parallel to a dashpot Ck) advanced with the incremental
   central-difference (trapezoidal) update, plus a linear parallel bond (per-area stiffnesses
   over a disc of radius lambda*min(r1,r2), with bending and twisting moments). The bond
   breaks when the largest tensile or shear stress on the disc exceeds its strength.
   Conventions and formulas: docs/bond_burgers.md. */

#include "bond_burgers.h"
#include "fix_burgers_state.h"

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
#include <cstring>

using namespace LAMMPS_NS;
using namespace BurgersBond;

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
// constants of the incremental Burger's update for one direction at one time step
struct BurgersStep {
  double A, B, C, D, g;    // g = dt / (2 Ck)
  double E;                // 1 - B/A, the same double as evaluated inline
  void set(double km, double cm, double kk, double ck, double dt)
  {
    g = dt / (2.0 * ck);
    A = 1.0 + kk * g;
    B = 1.0 - kk * g;
    C = g / A + 1.0 / km + dt / (2.0 * cm);
    D = g / A - 1.0 / km + dt / (2.0 * cm);
    E = 1.0 - B / A;
  }
  // advance force f and Kelvin displacement uk by the displacement increment du
  inline void advance(double du, double &f, double &uk) const
  {
    const double fnew = (du + E * uk - D * f) / C;
    uk = (B * uk + g * (fnew + f)) / A;
    f = fnew;
  }
};

}    // namespace LAMMPS_NS

namespace {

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

// rotate w by the minimal rotation that maps unit vector a onto unit vector b (c = a.b, k = a x b)
inline void rotate_min(double *w, const double *k, double c)
{
  double kw[3];
  cross3(k, w, kw);
  const double s = dot3(k, w) / (1.0 + c);
  for (int d = 0; d < 3; d++) w[d] = w[d] * c + kw[d] + k[d] * s;
}

// rotate w (perpendicular to unit n) about n by the angle whose cosine/sine are cs/sn,
// then remove any component along n left by round-off
inline void spin_about(double *w, const double *n, double cs, double sn)
{
  double nw[3];
  cross3(n, w, nw);
  for (int d = 0; d < 3; d++) w[d] = w[d] * cs + nw[d] * sn;
  const double wn = dot3(w, n);
  for (int d = 0; d < 3; d++) w[d] -= wn * n[d];
}

}    // namespace

/* ---------------------------------------------------------------------- */

BondBurgers::BondBurgers(LAMMPS *lmp) :
    Bond(lmp), store(nullptr), stn_(nullptr), sts_(nullptr), nstep_(0)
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
  delete[] stn_;
  delete[] sts_;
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

/* ---------------------------------------------------------------------- */

void BondBurgers::compute(int eflag, int vflag)
{
  ev_init(eflag, vflag);

  // the per-bond working copy, in bond-list order; rebuilt only when the bond list was
  // rebuilt (or at the first call of a run)
  store->ensure_current();

  double **x = atom->x;
  double **v = atom->v;
  double **omega = atom->omega;
  double **f = atom->f;
  double **torque = atom->torque;
  const double *radius = atom->radius;
  const int nlocal = atom->nlocal;
  const int newton_bond = force->newton_bond;
  int **bondlist = neighbor->bondlist;
  const int nbondlist = neighbor->nbondlist;
  const double dt = update->dt;
  const bool advance = !update->setupflag;
  double *const bstate = store->bstate;
  const BurgersBondRef *const bref = store->bref;

  // step constants per bond type
  const int ntypes = atom->nbondtypes;
  if (ntypes + 1 > nstep_) {
    delete[] stn_;
    delete[] sts_;
    nstep_ = ntypes + 1;
    stn_ = new BurgersStep[nstep_];
    sts_ = new BurgersStep[nstep_];
  }
  BurgersStep *const stn = stn_;
  BurgersStep *const sts = sts_;
  for (int t = 1; t <= ntypes; t++) {
    stn[t].set(coeff_[KMN][t], coeff_[CMN][t], coeff_[KKN][t], coeff_[CKN][t], dt);
    sts[t].set(coeff_[KMS][t], coeff_[CMS][t], coeff_[KKS][t], coeff_[CKS][t], dt);
  }

  for (int nb = 0; nb < nbondlist; nb++) {
    const int type = bondlist[nb][2];
    if (type <= 0) continue;
    const BurgersBondRef &ref = bref[nb];
    const int ia = ref.ia, ib = ref.ib;    // a = lower atom ID: same arithmetic on every rank
    double *const s = bstate + static_cast<bigint>(nb) * NB;

    double del[3] = {x[ia][0] - x[ib][0], x[ia][1] - x[ib][1], x[ia][2] - x[ib][2]};
    const double r = sqrt(dot3(del, del));
    if (r <= 0.0) error->one(FLERR, "Bond style burgers: atoms {} and {} coincide", ref.ta, ref.tb);
    const double n[3] = {del[0] / r, del[1] / r, del[2] / r};

    const double rada = radius[ia], radb = radius[ib];
    const double R = coeff_[LAMBDA][type] * ((rada < radb) ? rada : radb);
    const double area = M_PI * R * R;
    const double inertia = 0.25 * M_PI * R * R * R * R;    // I; J = 2 I
    const double la = r * rada / (rada + radb), lb = r - la;

    if (s[STATUS] == 0.0) {
      // fresh bond (or the bond list changed under its slot): start from zero load
      memset(s, 0, sizeof(double) * NB);
      s[STATUS] = 1.0;
      s[RPREV] = r;
      for (int d = 0; d < 3; d++) s[NPREV + d] = n[d];
    } else if (s[STATUS] == 2.0) {
      bondlist[nb][2] = 0;
      continue;
    } else if (advance) {
      // 1. carry the stored vectors into the bond's new frame
      double *np = s + NPREV;
      const double c = dot3(np, n);
      double k[3];
      cross3(np, n, k);
      const double phi = 0.5 * (dot3(omega[ia], n) + dot3(omega[ib], n)) * dt;
      const double cs = cos(phi), sn = sin(phi);
      double *vecs[4] = {s + FSB, s + UKS, s + FSP, s + MB};
      for (double *w : vecs) {
        if (c > -0.999999) rotate_min(w, k, c);
        spin_about(w, n, cs, sn);
      }

      // 2. increments over the step: normal (approach > 0), shear at the contact point,
      //    relative rotation
      const double dun = s[RPREV] - r;
      double wsum[3], wxn[3], vrel[3];
      for (int d = 0; d < 3; d++) wsum[d] = la * omega[ia][d] + lb * omega[ib][d];
      cross3(wsum, n, wxn);
      for (int d = 0; d < 3; d++) vrel[d] = v[ia][d] - v[ib][d] - wxn[d];
      const double vn = dot3(vrel, n);
      double dus[3];
      for (int d = 0; d < 3; d++) dus[d] = (vrel[d] - vn * n[d]) * dt;
      double dth[3];
      for (int d = 0; d < 3; d++) dth[d] = (omega[ia][d] - omega[ib][d]) * dt;
      const double dtt = dot3(dth, n);

      if (fabs(dun) > 0.5 * r || sqrt(dot3(dus, dus)) > 0.5 * r)
        error->one(FLERR, "Bond style burgers: bond {}-{} changed by more than half its length "
                   "in one step (step {}); the time step {} s is too large for this bond's "
                   "stiffness (see lmpdem.plugin.burgers_critical_timestep_s)",
                   ref.ta, ref.tb, update->ntimestep, dt);

      // 3. Burger's bodies
      stn[type].advance(dun, s[FNB], s[UKN]);
      for (int d = 0; d < 3; d++) sts[type].advance(dus[d], s[FSB + d], s[UKS + d]);

      // 4. parallel bond
      const double kna = coeff_[PBKN][type] * area, ksa = coeff_[PBKS][type] * area;
      const double kni = coeff_[PBKN][type] * inertia, ksj = coeff_[PBKS][type] * 2.0 * inertia;
      s[FNP] += kna * dun;
      for (int d = 0; d < 3; d++) {
        s[FSP + d] += ksa * dus[d];
        s[MB + d] += kni * (dth[d] - dtt * n[d]);
      }
      s[MT] += ksj * dtt;

      s[RPREV] = r;
      for (int d = 0; d < 3; d++) np[d] = n[d];
      if (!std::isfinite(s[FNB] + s[FNP] + s[FSB] + s[FSB + 1] + s[FSB + 2] + s[MB] + s[MT]))
        error->one(FLERR, "Bond style burgers: force of bond {}-{} is not finite at step {}; "
                   "the time step {} s is too large for this bond's stiffness (see "
                   "lmpdem.plugin.burgers_critical_timestep_s)", ref.ta, ref.tb,
                   update->ntimestep, dt);

      // 5. breakage on the whole bond's forces and moments
      const double fn = s[FNB] + s[FNP];
      double fs[3];
      for (int d = 0; d < 3; d++) fs[d] = s[FSB + d] + s[FSP + d];
      const double sig = -fn / area + sqrt(dot3(s + MB, s + MB)) * R / inertia;
      const double tau = sqrt(dot3(fs, fs)) / area + fabs(s[MT]) * R / (2.0 * inertia);
      const double sigc = coeff_[SIGC][type], tauc = coeff_[TAUC][type];
      if ((sigc > 0.0 && sig > sigc) || (tauc > 0.0 && tau > tauc)) {
        s[STATUS] = 2.0;
        bondlist[nb][2] = 0;
        break_in_lists(ref);
        // write through: a rebuilt bond list may leave the broken bond out
        if (ia < nlocal) store->gather_atom(ia);
        if (ib < nlocal) store->gather_atom(ib);
        if (ia < nlocal) store->nbroken += 1.0;    // counted once, by the lower ID's owner
        continue;
      }
    }

    // forces and torques: on a, normal push along n, shear opposite the resistance vector
    const double fn = s[FNB] + s[FNP];
    double fa[3], fsv[3];
    for (int d = 0; d < 3; d++) {
      fsv[d] = s[FSB + d] + s[FSP + d];
      fa[d] = fn * n[d] - fsv[d];
    }
    double nxf[3];
    cross3(n, fsv, nxf);
    double ma[3];
    for (int d = 0; d < 3; d++) ma[d] = s[MB + d] + s[MT] * n[d];

    if (newton_bond || ia < nlocal) {
      for (int d = 0; d < 3; d++) {
        f[ia][d] += fa[d];
        torque[ia][d] += la * nxf[d] - ma[d];
      }
    }
    if (newton_bond || ib < nlocal) {
      for (int d = 0; d < 3; d++) {
        f[ib][d] -= fa[d];
        torque[ib][d] += lb * nxf[d] + ma[d];
      }
    }

    if (evflag) {
      const double e = eflag ? bond_energy(type, s, area, inertia) : 0.0;
      ev_tally_xyz(ia, ib, nlocal, newton_bond, e, fa[0], fa[1], fa[2], del[0], del[1], del[2]);
    }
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
