/* lmpdem: per-atom store of the per-bond state of bond style burgers.
   Part of lmpdem, GPL-2.0-or-later.

   Each owned atom keeps one slot of BurgersSlot::NS doubles per entry of its bond list
   (atom->bond_per_atom entries). The arrays follow the atom through sorting, migration to
   other ranks (grow/copy/exchange callbacks) and restart files (restart callback). */

#include "fix_burgers_state.h"

#include "atom.h"
#include "error.h"
#include "memory.h"

#include <mpi.h>
#include <cstring>

using namespace LAMMPS_NS;

FixBurgersState::FixBurgersState(LAMMPS *lmp, int narg, char **arg) :
    Fix(lmp, narg, arg), state(nullptr), maxbond(0), width(0), nbroken(0.0), nmax_alloc(0)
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
  width = maxbond * BurgersSlot::NS;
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
}

int FixBurgersState::setmask()
{
  return 0;
}

void FixBurgersState::grow_arrays(int nmax)
{
  memory->grow(state, nmax, width, "burgers/state:state");
  for (int i = nmax_alloc; i < nmax; i++) memset(state[i], 0, sizeof(double) * width);
  if (nmax > nmax_alloc) nmax_alloc = nmax;
}

void FixBurgersState::copy_arrays(int i, int j, int /*delflag*/)
{
  memcpy(state[j], state[i], sizeof(double) * width);
}

void FixBurgersState::set_arrays(int i)
{
  memset(state[i], 0, sizeof(double) * width);
}

int FixBurgersState::pack_exchange(int i, double *buf)
{
  memcpy(buf, state[i], sizeof(double) * width);
  return width;
}

int FixBurgersState::unpack_exchange(int nlocal, double *buf)
{
  memcpy(state[nlocal], buf, sizeof(double) * width);
  return width;
}

int FixBurgersState::pack_restart(int i, double *buf)
{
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
  // a restart written with fewer bond slots per atom fills the first ones
  int ncopy = (n < width) ? n : width;
  ncopy -= ncopy % BurgersSlot::NS;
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
  return static_cast<double>(nmax_alloc) * width * sizeof(double);
}
