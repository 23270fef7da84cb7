/* lmpdem: pair style burgers/contact. Part of lmpdem, GPL-2.0-or-later.

   Models, per pair of atom types (pair_coeff):
   - burgers Kmn Cmn Kkn Ckn Kms Cms Kks Cks mu: the Burger's body (Maxwell spring Km and
     dashpot Cm in series with a Kelvin spring Kk parallel to a dashpot Ck) in the normal
     direction and in shear, advanced with the same incremental trapezoidal update as bond
     style burgers. Normal: compression only (a gap in series: the body's force never goes
     below zero). Shear: a Coulomb slider in series (|Fs| <= mu Fn). The Kelvin element is
     always advanced with the force the body did carry, so a capped body creeps on correctly.
   - slip E kratio mu e: PFC's linear contact, kn = E pi min(r1,r2)^2 / (r1+r2), ks = kn /
     kratio, Coulomb slip at mu times the linear normal force, and normal and shear dashpots
     of critical damping ratio beta = -ln e / sqrt(pi^2 + ln^2 e) on the contact's effective
     mass (rigid bodies count with their whole mass), which give the normal restitution e of
     a linear contact exactly.
   - none: no interaction.
   A pair joined by an intact bond (bond type > 0) is left to the bond. Conventions and
   formulas: docs/contact_burgers.md. */

#include "pair_burgers_contact.h"
#include "burgers_math.h"
#include "fix_burgers_state.h"
#include "fix_contact_state.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "force.h"
#include "memory.h"
#include "modify.h"
#include "neigh_list.h"
#include "neighbor.h"
#include "update.h"
#include "utils.h"

#include <mpi.h>
#include <cmath>
#include <cstring>

using namespace LAMMPS_NS;
using namespace BurgersMath;
using ContactSlot::NC;

static const char *const STORE_ID = "BURGERS_CONTACTS";
static const char *const STORE_STYLE = "burgers/contact/state";
static constexpr int DEFAULT_MAXC = 20;

enum { KMN, CMN, KKN, CKN, KMS, CMS, KKS, CKS, MU_B, NB_COEFF };
enum { E_S, KRATIO, MU_S, REST, NS_COEFF };
static const char *const BURGERS_NAME[NB_COEFF] = {"Kmn", "Cmn", "Kkn", "Ckn", "Kms",
                                                   "Cms", "Kks", "Cks", "mu"};
static const char *const BURGERS_UNIT[NB_COEFF] = {"N/m", "N s/m", "N/m", "N s/m", "N/m",
                                                   "N s/m", "N/m", "N s/m", "1"};
static const char *const SLIP_NAME[NS_COEFF] = {"E", "kratio", "mu", "e"};
static const char *const SLIP_UNIT[NS_COEFF] = {"Pa", "1", "1", "1"};

namespace LAMMPS_NS {
struct ContactType {
  int model = PairBurgersContact::NONE;
  double v[NB_COEFF] = {0.0};    // coefficients as given
  BurgersStep n, s;              // Burger's bodies at the current time step
  double beta = 0.0;             // slip: critical damping ratio of the dashpots
};
}    // namespace LAMMPS_NS

/* ---------------------------------------------------------------------- */

PairBurgersContact::PairBurgersContact(LAMMPS *lmp) :
    Pair(lmp), maxc(DEFAULT_MAXC), ct(nullptr), nct(0), maxrad(nullptr), store(nullptr),
    fix_rigid(nullptr), mass_rigid(nullptr), nmax_rigid(0), tc_dt(-1.0)
{
  single_enable = 0;
  restartinfo = 0;    // decks give pair_style and pair_coeff again after read_restart
  finitecutflag = 1;
  comm_forward = 1;    // rigid-body masses of ghost atoms
  no_virial_fdotr_compute = 1;
}

PairBurgersContact::~PairBurgersContact()
{
  delete[] ct;
  memory->destroy(mass_rigid);
  if (allocated) {
    memory->destroy(setflag);
    memory->destroy(cutsq);
    memory->destroy(maxrad);
  }
}

void PairBurgersContact::allocate()
{
  allocated = 1;
  const int np1 = atom->ntypes + 1;
  memory->create(setflag, np1, np1, "pair:setflag");
  memory->create(cutsq, np1, np1, "pair:cutsq");
  memory->create(maxrad, np1, "pair:maxrad");
  for (int i = 0; i < np1; i++) {
    maxrad[i] = 0.0;
    for (int j = 0; j < np1; j++) setflag[i][j] = 0;
  }
  nct = np1 * np1;
  ct = new ContactType[nct];
}

/* ---------------------------------------------------------------------- */

void PairBurgersContact::settings(int narg, char **arg)
{
  if (narg > 1)
    error->all(FLERR, "Pair style burgers/contact takes at most one argument (contact slots "
               "per atom), got {}", narg);
  maxc = DEFAULT_MAXC;
  if (narg == 1) maxc = utils::inumeric(FLERR, arg[0], false, lmp);
  if (maxc < 1 || maxc > 1000)
    error->all(FLERR, "Pair style burgers/contact: contact slots per atom = {} must be in "
               "1..1000", maxc);
}

void PairBurgersContact::coeff(int narg, char **arg)
{
  if (narg < 3)
    error->all(FLERR, "Pair coeff for burgers/contact: expected 'I J burgers Kmn Cmn Kkn Ckn "
               "Kms Cms Kks Cks mu', 'I J slip E kratio mu e' or 'I J none'");
  if (!allocated) allocate();
  int ilo, ihi, jlo, jhi;
  utils::bounds(FLERR, arg[0], 1, atom->ntypes, ilo, ihi, error);
  utils::bounds(FLERR, arg[1], 1, atom->ntypes, jlo, jhi, error);

  ContactType c;
  const std::string kind = arg[2];
  int nv = 0;
  const char *const *name = nullptr;
  const char *const *unit = nullptr;
  if (kind == "burgers") {
    c.model = BURGERS;
    nv = NB_COEFF;
    name = BURGERS_NAME;
    unit = BURGERS_UNIT;
  } else if (kind == "slip") {
    c.model = SLIP;
    nv = NS_COEFF;
    name = SLIP_NAME;
    unit = SLIP_UNIT;
  } else if (kind == "none") {
    c.model = NONE;
  } else {
    error->all(FLERR, "Pair coeff for burgers/contact: model '{}' for types {} {} is not one "
               "of burgers, slip, none", kind, arg[0], arg[1]);
  }
  if (narg != 3 + nv)
    error->all(FLERR, "Pair coeff for burgers/contact: model {} takes {} values, got {}", kind,
               nv, narg - 3);
  for (int k = 0; k < nv; k++) {
    const double val = utils::numeric(FLERR, arg[3 + k], false, lmp);
    bool ok = std::isfinite(val);
    const char *need = "finite";
    if (ok && c.model == BURGERS) {
      ok = (k == MU_B) ? val >= 0.0 : val > 0.0;
      need = (k == MU_B) ? ">= 0" : "> 0";
    } else if (ok && c.model == SLIP) {
      if (k == E_S || k == KRATIO) {
        ok = val > 0.0;
        need = "> 0";
      } else if (k == MU_S) {
        ok = val >= 0.0;
        need = ">= 0";
      } else {
        ok = val > 0.0 && val <= 1.0;
        need = "in (0, 1]";
      }
    }
    if (!ok)
      error->all(FLERR, "Pair coeff for burgers/contact: {} {} = {} {} for types {} {} must be {}",
                 kind, name[k], arg[3 + k], unit[k], arg[0], arg[1], need);
    c.v[k] = val;
  }
  if (c.model == SLIP) {
    const double le = log(c.v[REST]);
    c.beta = -le / sqrt(M_PI * M_PI + le * le);
  }

  const int np1 = atom->ntypes + 1;
  int count = 0;
  for (int i = ilo; i <= ihi; i++)
    for (int j = (jlo > i ? jlo : i); j <= jhi; j++) {
      ct[i * np1 + j] = c;
      ct[j * np1 + i] = c;
      setflag[i][j] = 1;
      count++;
    }
  if (count == 0) error->all(FLERR, "Incorrect args for pair coefficients: no type pair matched");
  tc_dt = -1.0;
}

void PairBurgersContact::set_constants(double dt)
{
  for (int k = 0; k < nct; k++) {
    ContactType &c = ct[k];
    if (c.model != BURGERS) continue;
    c.n.set(c.v[KMN], c.v[CMN], c.v[KKN], c.v[CKN], dt);
    c.s.set(c.v[KMS], c.v[CMS], c.v[KKS], c.v[CKS], dt);
  }
  tc_dt = dt;
}

/* ---------------------------------------------------------------------- */

void PairBurgersContact::init_style()
{
  if (!atom->radius_flag || !atom->rmass_flag || !atom->omega_flag || !atom->torque_flag)
    error->all(FLERR, "Pair style burgers/contact requires per-atom radius, mass, omega and "
               "torque (atom_style sphere or bpm/sphere)");
  if (!comm->ghost_velocity)
    error->all(FLERR, "Pair style burgers/contact requires ghost atoms to carry velocities: "
               "add 'comm_modify vel yes'");
  if (force->newton_pair)
    error->all(FLERR, "Pair style burgers/contact keeps each contact's state on both of its "
               "atoms and needs Newton's third law off for pairs: use 'newton off' (or "
               "'newton off off' with bonds)");
  if (update->whichflag == 2)
    error->all(FLERR, "Pair style burgers/contact does not support energy minimization (its "
               "state advances with time steps)");
  if (atom->molecular && force->special_lj[1] != 1.0 && comm->me == 0)
    error->warning(FLERR, "Pair style burgers/contact: special_bonds lj 1-2 weight is not 1; "
                   "the spheres of a bond will never form a contact, even after it breaks");

  neighbor->add_request(this, NeighConst::REQ_SIZE);

  auto *fix = modify->get_fix_by_id(STORE_ID);
  if (!fix) fix = modify->add_fix(fmt::format("{} all {} {}", STORE_ID, STORE_STYLE, maxc));
  store = dynamic_cast<FixContactState *>(fix);
  if (!store)
    error->all(FLERR, "Pair style burgers/contact: fix ID {} exists but is not its contact store",
               STORE_ID);
  if (store->maxc != maxc)
    error->all(FLERR, "Pair style burgers/contact: the contact store has {} slots per atom, the "
               "pair style now asks for {}; give the same number at every pair_style command",
               store->maxc, maxc);

  fix_rigid = nullptr;
  for (const auto &ifix : modify->get_fix_list())
    if (ifix->rigid_flag) {
      if (fix_rigid)
        error->all(FLERR, "Pair style burgers/contact: only one fix rigid is supported");
      fix_rigid = ifix;
    }

  // neighbour cutoffs: the largest radius of each type
  const int np1 = atom->ntypes + 1;
  double *mine = new double[np1];
  for (int t = 0; t < np1; t++) mine[t] = 0.0;
  for (int i = 0; i < atom->nlocal; i++)
    if (atom->radius[i] > mine[atom->type[i]]) mine[atom->type[i]] = atom->radius[i];
  MPI_Allreduce(mine, maxrad, np1, MPI_DOUBLE, MPI_MAX, world);
  delete[] mine;

  set_constants(update->dt);
}

double PairBurgersContact::init_one(int i, int j)
{
  if (!setflag[i][j] && !setflag[j][i])
    error->all(FLERR, "Pair style burgers/contact: no pair_coeff for types {} {} (give a model, "
               "or 'none')", i, j);
  double cut = maxrad[i] + maxrad[j];
  if (cut <= 0.0) {    // no atoms of these types yet: the largest radius of any type
    for (int t = 1; t <= atom->ntypes; t++) cut = (2.0 * maxrad[t] > cut) ? 2.0 * maxrad[t] : cut;
  }
  return cut;
}

/* ---------------------------------------------------------------------- */

bool PairBurgersContact::bonded(int i, tagint partner) const
{
  const int nb = atom->num_bond[i];
  const tagint *ba = atom->bond_atom[i];
  for (int m = 0; m < nb; m++)
    if (ba[m] == partner) return atom->bond_type[i][m] > 0;
  return false;
}

void PairBurgersContact::full(int i, tagint partner) const
{
  error->one(FLERR, "Pair style burgers/contact: atom {} has more than {} contacts (new one "
             "with atom {} at step {}); give more slots: 'pair_style burgers/contact N' with a "
             "larger N", atom->tag[i], maxc, partner, update->ntimestep);
}

void PairBurgersContact::compute(int eflag, int vflag)
{
  ev_init(eflag, vflag);
  const double dt = update->dt;
  if (dt != tc_dt) set_constants(dt);
  const bigint now = update->ntimestep;
  const bigint since = now - 1;    // a contact advanced at the last step goes on
  const bool advance = !update->setupflag;
  const int nlocal = atom->nlocal;

  if (fix_rigid && neighbor->ago == 0) {
    int tmp;
    const int *body = static_cast<int *>(fix_rigid->extract("body", tmp));
    const double *mass_body = static_cast<double *>(fix_rigid->extract("masstotal", tmp));
    if (atom->nmax > nmax_rigid) {
      memory->destroy(mass_rigid);
      nmax_rigid = atom->nmax;
      memory->create(mass_rigid, nmax_rigid, "pair:mass_rigid");
    }
    for (int i = 0; i < nlocal; i++)
      mass_rigid[i] = (body && mass_body && body[i] >= 0) ? mass_body[body[i]] : 0.0;
    comm->forward_comm(this);
  }

  const double *const x = atom->x[0];
  const double *const v = atom->v[0];
  const double *const omega = atom->omega[0];
  double *const f = atom->f[0];
  double *const torque = atom->torque[0];
  const double *const radius = atom->radius;
  const double *const rmass = atom->rmass;
  const tagint *const tag = atom->tag;
  const int *const type = atom->type;
  const bool has_bonds = atom->molecular && atom->bond_atom && atom->num_bond;
  const int np1 = atom->ntypes + 1;

  const int inum = list->inum;
  const int *const ilist = list->ilist;
  const int *const numneigh = list->numneigh;
  int **const firstneigh = list->firstneigh;

  for (int ii = 0; ii < inum; ii++) {
    const int i = ilist[ii];
    const int *const jlist = firstneigh[i];
    const int jnum = numneigh[i];
    const V3 xi = load3(x + 3 * i);
    const double radi = radius[i];
    const ContactType *const cti = ct + type[i] * np1;

    for (int jj = 0; jj < jnum; jj++) {
      const int j = jlist[jj] & NEIGHMASK;
      const V3 dij = xi - load3(x + 3 * j);
      const double rsq = dot(dij, dij);
      const double radsum = radi + radius[j];
      if (rsq >= radsum * radsum) continue;
      const ContactType &c = cti[type[j]];
      if (c.model == NONE) continue;
      if (has_bonds && bonded(i, tag[j])) continue;

      // the lower atom ID first: the same arithmetic on the ranks of both atoms
      const bool swap = tag[j] < tag[i];
      const int ia = swap ? j : i, ib = swap ? i : j;
      const double r = sqrt(rsq);
      if (r <= 0.0)
        error->one(FLERR, "Pair style burgers/contact: atoms {} and {} coincide", tag[ia], tag[ib]);
      const V3 n = (swap ? dij * -1.0 : dij) * (1.0 / r);
      const double la = r * radius[ia] / radsum, lb = r - la;

      // the state of the contact at the last step, or a fresh one
      double st[NC];
      const int mi = store->find(i, tag[j], since);
      const bool fresh = mi < 0;
      if (!fresh) {
        memcpy(st, store->slot(i, mi), sizeof(st));
      } else {
        for (double &s : st) s = 0.0;
        st[ContactSlot::RPREV] = radsum;
        store3(st + ContactSlot::NPREV, n);
      }

      const V3 wa = load3(omega + 3 * ia), wb = load3(omega + 3 * ib);
      const V3 vrel = load3(v + 3 * ia) - load3(v + 3 * ib) - cross(wa * la + wb * lb, n);
      const double vn = dot(vrel, n);    // rate of change of r: < 0 when approaching
      const V3 vt = vrel - n * vn;
      V3 fs = load3(st + ContactSlot::FS);
      if (advance && !fresh) {
        // carry the stored shear vectors into the contact's new frame
        double cs, sn;
        cos_sin(0.5 * (dot(wa, n) + dot(wb, n)) * dt, cs, sn);
        FrameCarry fc;
        fc.set(load3(st + ContactSlot::NPREV), n, cs, sn);
        fs = fc.apply(fs);
        if (c.model == BURGERS)
          store3(st + ContactSlot::UKS, fc.apply(load3(st + ContactSlot::UKS)));
      }

      V3 fa, fsv;    // force on a, shear resistance
      double energy = 0.0;
      if (c.model == BURGERS) {
        double fn = st[ContactSlot::FN], ukn = st[ContactSlot::UKN];
        V3 uks = load3(st + ContactSlot::UKS);
        if (advance) {
          const double dun = st[ContactSlot::RPREV] - r;    // approach over the step
          const V3 dus = vt * dt;
          double fnew = c.n.trial(dun, fn, ukn);
          if (fnew < 0.0) fnew = 0.0;    // no tension: a gap opens in series
          c.n.kelvin(fnew, fn, ukn);
          V3 ft = {c.s.trial(dus.x, fs.x, uks.x), c.s.trial(dus.y, fs.y, uks.y),
                   c.s.trial(dus.z, fs.z, uks.z)};
          const double ftm = sqrt(dot(ft, ft)), ftmax = c.v[MU_B] * fn;
          if (ftm > ftmax) ft = (ftm > 0.0) ? ft * (ftmax / ftm) : ft;    // Coulomb slip
          c.s.kelvin(ft.x, fs.x, uks.x);
          c.s.kelvin(ft.y, fs.y, uks.y);
          c.s.kelvin(ft.z, fs.z, uks.z);
          if (!std::isfinite(fn + fs.x + fs.y + fs.z))
            error->one(FLERR, "Pair style burgers/contact: force of contact {}-{} is not finite "
                       "at step {}; the time step {} s is too large", tag[ia], tag[ib], now, dt);
          st[ContactSlot::FN] = fn;
          st[ContactSlot::UKN] = ukn;
          store3(st + ContactSlot::UKS, uks);
        }
        fsv = fs;
        fa = n * fn - fs;
        if (eflag)
          energy = 0.5 * fn * fn / c.v[KMN] + 0.5 * c.v[KKN] * ukn * ukn +
              0.5 * dot(fs, fs) / c.v[KMS] + 0.5 * c.v[KKS] * dot(uks, uks);
      } else {    // SLIP
        const double delta = radsum - r;
        const double rmin = (radius[ia] < radius[ib]) ? radius[ia] : radius[ib];
        const double kn = c.v[E_S] * M_PI * rmin * rmin / radsum;
        const double ks = kn / c.v[KRATIO];
        double ma = rmass[ia], mb = rmass[ib];
        if (mass_rigid) {
          if (mass_rigid[ia] > 0.0) ma = mass_rigid[ia];
          if (mass_rigid[ib] > 0.0) mb = mass_rigid[ib];
        }
        const double meff = ma * mb / (ma + mb);
        if (advance) fs = fs + vt * (ks * dt);
        const double fnl = kn * delta;
        const double fsm = sqrt(dot(fs, fs)), fsmax = c.v[MU_S] * fnl;
        V3 fd = {0.0, 0.0, 0.0};
        if (fsm > fsmax) {
          if (fsm > 0.0) fs = fs * (fsmax / fsm);    // sliding: no shear dashpot
        } else {
          fd = vt * (2.0 * c.beta * sqrt(meff * ks));
        }
        const double fn = fnl - 2.0 * c.beta * sqrt(meff * kn) * vn;
        fsv = fs + fd;
        fa = n * fn - fsv;
        if (eflag) energy = 0.5 * kn * delta * delta + 0.5 * dot(fs, fs) / ks;
      }

      if (advance) {
        store3(st + ContactSlot::FS, fs);
        store3(st + ContactSlot::NPREV, n);
        st[ContactSlot::RPREV] = r;
        const int m = fresh ? store->claim(i, tag[j], since) : mi;
        if (m < 0) full(i, tag[j]);
        memcpy(store->slot(i, m), st, sizeof(st));
        store->stamp(i, m, now);
        if (j < nlocal) {
          const int mj = store->claim(j, tag[i], since);
          if (mj < 0) full(j, tag[i]);
          memcpy(store->slot(j, mj), st, sizeof(st));
          store->stamp(j, mj, now);
        }
      }

      const V3 nxf = cross(n, fsv);
      if (ia < nlocal) {
        double *const fi = f + 3 * ia, *const ti = torque + 3 * ia;
        store3(fi, load3(fi) + fa);
        store3(ti, load3(ti) + nxf * la);
      }
      if (ib < nlocal) {
        double *const fi = f + 3 * ib, *const ti = torque + 3 * ib;
        store3(fi, load3(fi) - fa);
        store3(ti, load3(ti) + nxf * lb);
      }
      if (evflag) {
        const V3 dab = n * r;
        ev_tally_xyz(ia, ib, nlocal, 0, energy, 0.0, fa.x, fa.y, fa.z, dab.x, dab.y, dab.z);
      }
    }
  }
}

/* ---------------------------------------------------------------------- */

bool PairBurgersContact::take_broken_bond(int ia, int ib, const double *s, double r,
                                          double &fn, double *fs)
{
  if (!store || !allocated) return false;
  const ContactType &c = ct[atom->type[ia] * (atom->ntypes + 1) + atom->type[ib]];
  if (c.model != BURGERS || r >= atom->radius[ia] + atom->radius[ib]) return false;
  double st[NC];
  st[ContactSlot::FN] = (s[BurgersBond::FNB] > 0.0) ? s[BurgersBond::FNB] : 0.0;
  st[ContactSlot::UKN] = s[BurgersBond::UKN];
  V3 f = load3(s + BurgersBond::FSB);
  const double fm = sqrt(dot(f, f)), fmax = c.v[MU_B] * st[ContactSlot::FN];
  if (fm > fmax) f = f * (fmax / fm);
  store3(st + ContactSlot::FS, f);
  for (int d = 0; d < 3; d++) {
    st[ContactSlot::UKS + d] = s[BurgersBond::UKS + d];
    st[ContactSlot::NPREV + d] = s[BurgersBond::NPREV + d];
  }
  st[ContactSlot::RPREV] = s[BurgersBond::RPREV];
  const bigint now = update->ntimestep;
  const int nlocal = atom->nlocal;
  for (int end = 0; end < 2; end++) {
    const int i = end ? ib : ia;
    if (i >= nlocal) continue;
    const tagint partner = atom->tag[end ? ia : ib];
    const int m = store->claim(i, partner, now - 1);
    if (m < 0) full(i, partner);
    memcpy(store->slot(i, m), st, sizeof(st));
    store->stamp(i, m, now);
  }
  fn = st[ContactSlot::FN];
  store3(fs, f);
  return true;
}

/* ---------------------------------------------------------------------- */

int PairBurgersContact::pack_forward_comm(int n, int *list, double *buf, int /*pbc_flag*/,
                                          int * /*pbc*/)
{
  for (int k = 0; k < n; k++) buf[k] = mass_rigid[list[k]];
  return n;
}

void PairBurgersContact::unpack_forward_comm(int n, int first, double *buf)
{
  for (int k = 0; k < n; k++) mass_rigid[first + k] = buf[k];
}

double PairBurgersContact::memory_usage()
{
  return static_cast<double>(nmax_rigid) * sizeof(double);
}
