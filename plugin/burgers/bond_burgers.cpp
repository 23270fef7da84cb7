/* lmpdem: bond style burgers. Part of lmpdem, GPL-2.0-or-later.

   Normal and shear directions each carry a Burger's body (Maxwell spring Km and dashpot Cm
   in series with a Kelvin spring Kk parallel to a dashpot Ck) advanced with the incremental
   central-difference (trapezoidal) update, plus a linear parallel bond (per-area stiffnesses
   over a disc of radius lambda*min(r1,r2), with bending and twisting moments). The bond
   breaks when the largest tensile or shear stress on the disc exceeds its strength.
   Conventions and formulas: docs/bond_burgers.md. */

#include "bond_burgers.h"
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
#include <cstring>

using namespace LAMMPS_NS;
using namespace BurgersBond;
using namespace BurgersMath;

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
// everything compute() needs of one bond type, computed once per run (and when dt changes)
struct BurgersType {
  BurgersMath::BurgersStep n, s;        // Burger's bodies, normal and shear
  double lambda;             // disc radius factor
  double pbkn, pbks;         // parallel-bond stiffnesses per area
  double sigc, tauc;         // strengths (0 = never breaks in that mode)
  int pb;                    // parallel bond present (pb_kn > 0 or pb_ks > 0)
  int brk;                   // may break (sigma_c > 0 or tau_c > 0)
};

}    // namespace LAMMPS_NS

/* ---------------------------------------------------------------------- */

BondBurgers::BondBurgers(LAMMPS *lmp) :
    Bond(lmp), store(nullptr), contact(nullptr), tc_(nullptr), ntc_(0), tc_dt_(-1.0)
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

  // per-atom arrays as flat xyz triples (LAMMPS allocates them contiguously)
  const double *const __restrict x = atom->x[0];
  const double *const __restrict v = atom->v[0];
  const double *const __restrict omega = atom->omega[0];
  double *const __restrict f = atom->f[0];
  double *const __restrict torque = atom->torque[0];
  const double *const __restrict radius = atom->radius;
  const int nlocal = atom->nlocal;
  const int newton_bond = force->newton_bond;
  int **bondlist = neighbor->bondlist;
  const bool advance = !update->setupflag;
  double *const bstate = store->bstate;
  const BurgersBondRef *const bref = store->bref;
  const BurgersType *const tc = tc_;

  for (int nb = 0; nb < nbondlist; nb++) {
    const int type = bondlist[nb][2];
    if (type <= 0) continue;
    const BurgersType &tp = tc[type];
    const BurgersBondRef &ref = bref[nb];
    const int ia = ref.ia, ib = ref.ib;    // a = lower atom ID: same arithmetic on every rank
    double *const __restrict s = bstate + static_cast<bigint>(nb) * NB;

    const V3 del = load3(x + 3 * ia) - load3(x + 3 * ib);
    const double r = sqrt(dot(del, del));
    if (r <= 0.0) error->one(FLERR, "Bond style burgers: atoms {} and {} coincide", ref.ta, ref.tb);
    const V3 n = del * (1.0 / r);

    const double rada = radius[ia], radb = radius[ib];
    const double R = tp.lambda * ((rada < radb) ? rada : radb);
    const double area = M_PI * R * R;
    const double inertia = 0.25 * M_PI * R * R * R * R;    // I; J = 2 I
    const double la = r * rada / (rada + radb), lb = r - la;

    const double status = s[STATUS];
    if (status == 0.0) {
      // fresh bond (or the bond list changed under its slot): start from zero load
      memset(s, 0, sizeof(double) * NB);
      s[STATUS] = 1.0;
      s[RPREV] = r;
      store3(s + NPREV, n);
    } else if (status == 2.0) {
      bondlist[nb][2] = 0;
      continue;
    }
    // the state in registers: Burger's normal force and Kelvin displacement, shear force
    // and Kelvin displacement vectors, parallel-bond forces and moments
    double fnb = s[FNB], ukn = s[UKN], fnp = s[FNP], mt = s[MT];
    V3 fsb = load3(s + FSB), uks = load3(s + UKS), fsp = load3(s + FSP), mb = load3(s + MB);

    const V3 wa = load3(omega + 3 * ia), wb = load3(omega + 3 * ib);
    if (status != 0.0 && advance) {
      // 1. carry the stored vectors into the bond's new frame
      const double wan = dot(wa, n), wbn = dot(wb, n);
      double cs, sn;
      cos_sin(0.5 * (wan + wbn) * dt, cs, sn);
      FrameCarry fc;
      fc.set(load3(s + NPREV), n, cs, sn);
      fsb = fc.apply(fsb);
      uks = fc.apply(uks);
      if (tp.pb) {    // without a parallel bond its forces and moments stay zero
        fsp = fc.apply(fsp);
        mb = fc.apply(mb);
      }

      // 2. increments over the step: normal (approach > 0), shear at the contact point,
      //    relative rotation
      const double dun = s[RPREV] - r;
      const V3 wxn = cross(wa * la + wb * lb, n);
      const V3 vrel = load3(v + 3 * ia) - load3(v + 3 * ib) - wxn;
      const double vn = dot(vrel, n);
      const V3 dus = (vrel - n * vn) * dt;

      if (fabs(dun) > 0.5 * r || dot(dus, dus) > 0.25 * r * r)
        error->one(FLERR, "Bond style burgers: bond {}-{} changed by more than half its length "
                   "in one step (step {}); the time step {} s is too large for this bond's "
                   "stiffness (see lmpdem.plugin.burgers_critical_timestep_s)",
                   ref.ta, ref.tb, update->ntimestep, dt);

      // 3. Burger's bodies
      tp.n.advance(dun, fnb, ukn);
      tp.s.advance(dus.x, fsb.x, uks.x);
      tp.s.advance(dus.y, fsb.y, uks.y);
      tp.s.advance(dus.z, fsb.z, uks.z);

      // 4. parallel bond
      if (tp.pb) {
        const V3 dth = (wa - wb) * dt;
        const double dtt = (wan - wbn) * dt;
        const double kna = tp.pbkn * area, ksa = tp.pbks * area;
        const double kni = tp.pbkn * inertia, ksj = tp.pbks * 2.0 * inertia;
        fnp += kna * dun;
        fsp = fsp + dus * ksa;
        mb = mb + (dth - n * dtt) * kni;
        mt += ksj * dtt;
      }

      s[RPREV] = r;
      store3(s + NPREV, n);
      s[FNB] = fnb;
      s[UKN] = ukn;
      store3(s + FSB, fsb);
      store3(s + UKS, uks);
      s[FNP] = fnp;
      store3(s + FSP, fsp);
      store3(s + MB, mb);
      s[MT] = mt;
      if (!std::isfinite(fnb + fnp + fsb.x + fsb.y + fsb.z + mb.x + mt))
        error->one(FLERR, "Bond style burgers: force of bond {}-{} is not finite at step {}; "
                   "the time step {} s is too large for this bond's stiffness (see "
                   "lmpdem.plugin.burgers_critical_timestep_s)", ref.ta, ref.tb,
                   update->ntimestep, dt);

      // 5. breakage on the whole bond's forces and moments:
      //    sigma = -F_n/A + |M_b| R/I, tau = |F_s|/A + |M_t| R/J, with R/I = 4/(A R), J = 2 I
      if (tp.brk) {
        const double q = 1.0 / (area * R);
        const double iarea = q * R;
        const V3 fs = fsb + fsp;
        const double sig = -(fnb + fnp) * iarea + sqrt(dot(mb, mb)) * (4.0 * q);
        const double tau = sqrt(dot(fs, fs)) * iarea + fabs(mt) * (2.0 * q);
        if ((tp.sigc > 0.0 && sig > tp.sigc) || (tp.tauc > 0.0 && tau > tp.tauc)) {
          s[STATUS] = 2.0;
          bondlist[nb][2] = 0;
          break_in_lists(ref);
          // write through: a rebuilt bond list may leave the broken bond out
          if (ia < nlocal) store->gather_atom(ia);
          if (ib < nlocal) store->gather_atom(ib);
          if (ia < nlocal) store->nbroken += 1.0;    // counted once, by the lower ID's owner
          // with pair style burgers/contact the Burger's body goes on as a contact from this
          // step on: it acts now with the force the contact carries (no step without force)
          double fsc[3];
          if (!contact || !contact->take_broken_bond(ia, ib, s, r, fnb, fsc)) continue;
          fsb = load3(fsc);
          fnp = mt = 0.0;
          fsp = mb = V3{0.0, 0.0, 0.0};
        }
      }
    }

    // forces and torques: on a, normal push along n, shear opposite the resistance vector
    const V3 fsv = fsb + fsp;
    const V3 fa = n * (fnb + fnp) - fsv;
    const V3 nxf = cross(n, fsv);
    const V3 ma = mb + n * mt;

    if (newton_bond || ia < nlocal) {
      double *const fi = f + 3 * ia, *const ti = torque + 3 * ia;
      store3(fi, load3(fi) + fa);
      store3(ti, load3(ti) + (nxf * la - ma));
    }
    if (newton_bond || ib < nlocal) {
      double *const fi = f + 3 * ib, *const ti = torque + 3 * ib;
      store3(fi, load3(fi) - fa);
      store3(ti, load3(ti) + (nxf * lb + ma));
    }

    if (evflag) {
      const double e = eflag ? bond_energy(type, s, area, inertia) : 0.0;
      ev_tally_xyz(ia, ib, nlocal, newton_bond, e, fa.x, fa.y, fa.z, del.x, del.y, del.z);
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
