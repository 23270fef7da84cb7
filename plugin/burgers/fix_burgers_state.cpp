/* lmpdem: per-bond state of bond style burgers. Part of lmpdem, GPL-2.0-or-later.

   Two copies of the state:

   - the per-atom store: each owned atom keeps one slot of BurgersSlot::NS doubles per entry
     of its bond list (atom->bond_per_atom entries). It follows the atom through sorting,
     migration to other ranks (grow/copy/exchange callbacks) and restart files (restart
     callback). With newton_bond off both owned atoms of a bond hold the same state.
   - the working copy: one record of BurgersBond::NB doubles per entry of neighbor->bondlist,
     in bond-list order, which is all that BondBurgers::compute() reads and writes. Records
     are stored in blocks of BurgersBond::BLOCK, field by field (fix_burgers_state.h), so the
     kernel moves each field of four bonds as one vector. A per-atom
     map slot2bond[i][m] names the record of slot m of owned atom i; it moves with the atom
     when LAMMPS copies atoms within the rank (sorting, holes left by departed atoms).

   At the first force call of a run the working copy is built from the store. When the bond
   list has been rebuilt (neighbor->lastcall changed) a new working copy is built from the
   old one through the maps (atoms that stayed on the rank) and from the store (atoms that
   arrived). The store is brought up to date atom by atom only when an atom leaves the rank
   (pack_exchange), is written to a restart file (pack_restart), when a bond breaks, and for
   all atoms at the end of a run (post_run). */

#include "fix_burgers_state.h"

#include "atom.h"
#include "error.h"
#include "memory.h"
#include "neighbor.h"

#include <mpi.h>
#include <cstring>

using namespace LAMMPS_NS;
using namespace FixConst;
using BurgersSlot::NS;
using BurgersBond::NB;

static constexpr int FROM_STORE = -1, NO_SLOT = -2;

FixBurgersState::FixBurgersState(LAMMPS *lmp, int narg, char **arg) :
    Fix(lmp, narg, arg), state(nullptr), maxbond(0), width(0), nbroken(0.0), bstate(nullptr),
    bref(nullptr), nbstate(0), live(false), nmax_alloc(0), maxbstate(0), bstate_old(nullptr),
    bref_old(nullptr), nbstate_old(0), stamp(-1), slot2bond(nullptr)
{
  if (narg != 3) error->all(FLERR, "Illegal fix {} command: it is internal to bond style burgers", style);
  if (atom->bond_per_atom <= 0)
    error->all(FLERR, "Fix {} (bond style burgers) needs atoms that can hold bonds", style);

  restart_peratom = 1;
  create_attribute = 1;
  scalar_flag = 1;
  global_freq = 1;
  extscalar = 0;

  maxbond = atom->bond_per_atom;
  width = maxbond * NS;
  maxexchange = width;    // Comm::exchange sizes its buffers from this

  grow_arrays(atom->nmax);
  atom->add_callback(Atom::GROW);
  atom->add_callback(Atom::RESTART);
}

FixBurgersState::~FixBurgersState()
{
  atom->delete_callback(id, Atom::GROW);
  atom->delete_callback(id, Atom::RESTART);
  memory->destroy(state);
  memory->destroy(slot2bond);
  memory->sfree(bstate);
  memory->sfree(bref);
  memory->sfree(bstate_old);
  memory->sfree(bref_old);
}

int FixBurgersState::setmask()
{
  return POST_RUN;
}

/* ----------------------------------------------------------------------
   store <-> working copy
------------------------------------------------------------------------- */

void FixBurgersState::clear_map(int i)
{
  for (int m = 0; m < maxbond; m++) slot2bond[i][m] = -1;
}

// write the live records of owned atom i back into its slots
void FixBurgersState::gather_atom(int i)
{
  const int nb = atom->num_bond[i];
  const tagint *ba = atom->bond_atom[i];
  const tagint me = atom->tag[i];
  const int *map = slot2bond[i];
  for (int m = 0; m < maxbond; m++) {
    const int n = map[m];
    if (n < 0) continue;
    if (m >= nb || n >= nbstate) continue;
    const BurgersBondRef &b = bref[n];
    const tagint partner = (me == b.ta) ? b.tb : b.ta;
    if (ba[m] != partner) continue;    // the bond list was edited under this slot
    double *dst = state[i] + m * NS;
    dst[BurgersSlot::TAG] = static_cast<double>(partner);
    BurgersBond::get(bstate, n, dst + 1);
  }
}

void FixBurgersState::gather()
{
  if (!live) return;
  const int nlocal = atom->nlocal;
  for (int i = 0; i < nlocal; i++) gather_atom(i);
  live = false;
}

// record of the previous working copy for the bond ta-tb held in slot m of owned atom i, or -1
int FixBurgersState::find_old(int i, int m, tagint ta, tagint tb) const
{
  const int *map = slot2bond[i];
  int n = map[m];
  if (n >= 0 && n < nbstate_old && bref_old[n].ta == ta && bref_old[n].tb == tb) return n;
  for (int k = 0; k < maxbond; k++) {    // the bond list was reordered under the slot
    n = map[k];
    if (n >= 0 && n < nbstate_old && bref_old[n].ta == ta && bref_old[n].tb == tb) return n;
  }
  return -1;
}

// build the working copy for the current neighbor->bondlist; from_live: the maps and the
// current working copy are up to date (a rebuild during a run), else only the store is
void FixBurgersState::scatter(bool from_live)
{
  const int nlocal = atom->nlocal;
  const int nbl = neighbor->nbondlist;
  int **bondlist = neighbor->bondlist;
  const tagint *tag = atom->tag;
  const int *num_bond = atom->num_bond;
  tagint **bond_atom = atom->bond_atom;

  // the current working copy becomes the old one; both always have room for maxbstate bonds
  std::swap(bstate, bstate_old);
  std::swap(bref, bref_old);
  nbstate_old = from_live ? nbstate : 0;
  if (nbl > maxbstate) {
    maxbstate = nbl + nbl / 8 + 16;
    const bigint nd = BurgersBond::doubles_for(maxbstate);
    bstate = static_cast<double *>(memory->srealloc(bstate, sizeof(double) * nd, "burgers/state:bstate"));
    bstate_old = static_cast<double *>(
        memory->srealloc(bstate_old, sizeof(double) * nd, "burgers/state:bstate"));
    bref = static_cast<BurgersBondRef *>(
        memory->srealloc(bref, sizeof(BurgersBondRef) * maxbstate, "burgers/state:bref"));
    bref_old = static_cast<BurgersBondRef *>(
        memory->srealloc(bref_old, sizeof(BurgersBondRef) * maxbstate, "burgers/state:bref"));
  }
  if (nbl > static_cast<int>(source.size())) source.resize(maxbstate);

  for (int n = 0; n < nbl; n++) {
    int ia = bondlist[n][0], ib = bondlist[n][1];
    if (tag[ib] < tag[ia]) std::swap(ia, ib);    // a = lower atom ID
    BurgersBondRef &b = bref[n];
    b.ia = ia;
    b.ib = ib;
    b.ta = tag[ia];
    b.tb = tag[ib];
    b.ma = b.mb = -1;
    if (ia < nlocal)
      for (int m = 0; m < num_bond[ia]; m++)
        if (bond_atom[ia][m] == b.tb) { b.ma = m; break; }
    if (ib < nlocal)
      for (int m = 0; m < num_bond[ib]; m++)
        if (bond_atom[ib][m] == b.ta) { b.mb = m; break; }

    // where the record comes from: the previous working copy (record >= 0), the slot of the
    // lower-ID atom if owned here, else of the other atom (FROM_STORE), or nowhere (NO_SLOT)
    const int i = (b.ma >= 0) ? ia : ib;
    const int m = (b.ma >= 0) ? b.ma : b.mb;
    if (m < 0) {
      if (bondlist[n][2] > 0)
        error->one(FLERR, "Bond style burgers: no state slot for bond {}-{}", b.ta, b.tb);
      source[n] = NO_SLOT;
    } else {
      const int nold = from_live ? find_old(i, m, b.ta, b.tb) : -1;
      source[n] = (nold >= 0) ? nold : FROM_STORE;
    }
  }

  // the usual case, a rebuilt list with the same bonds in the same order: keep the records
  // where they are instead of copying them
  bool inplace = from_live;
  for (int n = 0; inplace && n < nbl; n++)
    if (source[n] >= 0 && source[n] != n) inplace = false;
  if (inplace) std::swap(bstate, bstate_old);

  for (int n = 0; n < nbl; n++) {
    const int from = source[n];
    if (from >= 0) {
      if (!inplace) {
        double rec[NB];
        BurgersBond::get(bstate_old, from, rec);
        BurgersBond::put(bstate, n, rec);
      }
    } else if (from == NO_SLOT) {
      BurgersBond::zero(bstate, n);
    } else {
      const BurgersBondRef &b = bref[n];
      const bool own_a = b.ma >= 0;
      const double *src = own_a ? state[b.ia] + b.ma * NS : state[b.ib] + b.mb * NS;
      if (static_cast<tagint>(src[BurgersSlot::TAG]) != (own_a ? b.tb : b.ta))
        // the slot belongs to another bond (fresh bond, or the bond list changed under it)
        BurgersBond::zero(bstate, n);
      else
        BurgersBond::put(bstate, n, src + 1);
    }
  }

  for (int i = 0; i < nlocal; i++) clear_map(i);
  for (int n = 0; n < nbl; n++) {
    const BurgersBondRef &b = bref[n];
    if (b.ma >= 0) slot2bond[b.ia][b.ma] = n;
    if (b.mb >= 0) slot2bond[b.ib][b.mb] = n;
  }
  nbstate = nbl;
  nbstate_old = 0;
  stamp = neighbor->lastcall;
  live = true;
}

void FixBurgersState::post_run()
{
  gather();
}

bool FixBurgersState::lookup(int i, tagint partner, double *slot) const
{
  const int nb = atom->num_bond[i];
  const tagint *ba = atom->bond_atom[i];
  for (int m = 0; m < nb; m++) {
    if (ba[m] != partner) continue;
    const int n = live ? slot2bond[i][m] : -1;
    if (n >= 0 && n < nbstate) {
      slot[BurgersSlot::TAG] = static_cast<double>(partner);
      BurgersBond::get(bstate, n, slot + 1);
    } else {
      memcpy(slot, state[i] + m * NS, sizeof(double) * NS);
    }
    return true;
  }
  return false;
}

/* ----------------------------------------------------------------------
   per-atom callbacks
------------------------------------------------------------------------- */

void FixBurgersState::grow_arrays(int nmax)
{
  memory->grow(state, nmax, width, "burgers/state:state");
  memory->grow(slot2bond, nmax, maxbond, "burgers/state:slot2bond");
  for (int i = nmax_alloc; i < nmax; i++) {
    memset(state[i], 0, sizeof(double) * width);
    clear_map(i);
  }
  if (nmax > nmax_alloc) nmax_alloc = nmax;
}

void FixBurgersState::copy_arrays(int i, int j, int /*delflag*/)
{
  // the atom's working-copy records stay valid: its map moves with it
  memcpy(state[j], state[i], sizeof(double) * width);
  memcpy(slot2bond[j], slot2bond[i], sizeof(int) * maxbond);
}

void FixBurgersState::set_arrays(int i)
{
  memset(state[i], 0, sizeof(double) * width);
  clear_map(i);
}

int FixBurgersState::pack_exchange(int i, double *buf)
{
  if (live) gather_atom(i);
  memcpy(buf, state[i], sizeof(double) * width);
  return width;
}

int FixBurgersState::unpack_exchange(int nlocal, double *buf)
{
  memcpy(state[nlocal], buf, sizeof(double) * width);
  clear_map(nlocal);
  return width;
}

int FixBurgersState::pack_restart(int i, double *buf)
{
  if (live) gather_atom(i);
  buf[0] = width + 1;
  memcpy(buf + 1, state[i], sizeof(double) * width);
  return width + 1;
}

void FixBurgersState::unpack_restart(int nlocal, int nth)
{
  double **extra = atom->extra;
  int m = 0;
  for (int k = 0; k < nth; k++) m += static_cast<int>(extra[nlocal][m]);
  int n = static_cast<int>(extra[nlocal][m]) - 1;
  m++;
  memset(state[nlocal], 0, sizeof(double) * width);
  clear_map(nlocal);
  // a restart written with fewer bond slots per atom fills the first ones
  int ncopy = (n < width) ? n : width;
  ncopy -= ncopy % NS;
  memcpy(state[nlocal], &extra[nlocal][m], sizeof(double) * ncopy);
}

int FixBurgersState::size_restart(int /*i*/)
{
  return width + 1;
}

int FixBurgersState::maxsize_restart()
{
  return width + 1;
}

double FixBurgersState::compute_scalar()
{
  double all = 0.0;
  MPI_Allreduce(&nbroken, &all, 1, MPI_DOUBLE, MPI_SUM, world);
  return all;
}

double FixBurgersState::memory_usage()
{
  return static_cast<double>(nmax_alloc) * (width * sizeof(double) + maxbond * sizeof(int)) +
      2.0 * (BurgersBond::doubles_for(maxbstate) * sizeof(double) +
             maxbstate * sizeof(BurgersBondRef)) +
      static_cast<double>(source.capacity()) * sizeof(int);
}
