/* lmpdem: per-contact state of pair style burgers/contact. Part of lmpdem, GPL-2.0-or-later.

   Every owned atom keeps a row of maxc contact slots: the partner's atom ID, the step the
   contact was last advanced at, and ContactSlot::NC doubles of state. With newton_pair off
   (which the pair style requires) a contact is advanced by the rank of each owned atom of
   the pair in the same arithmetic (lower atom ID first), so both atoms hold the same state
   and no state is ever communicated between ranks except with the atom itself (exchange,
   restart). A slot not advanced in the last step is free: a contact that opened is
   forgotten without a sweep. */

#include "fix_contact_state.h"

#include "atom.h"
#include "error.h"
#include "memory.h"
#include "utils.h"

#include <mpi.h>
#include <cstring>

using namespace LAMMPS_NS;
using namespace FixConst;
using ContactSlot::NC;

FixContactState::FixContactState(LAMMPS *lmp, int narg, char **arg) :
    Fix(lmp, narg, arg), cs(nullptr), maxc(0), width(0), most(0), nmax_alloc(0)
{
  if (narg != 4)
    error->all(FLERR, "Illegal fix {} command: it is internal to pair style burgers/contact", style);
  maxc = utils::inumeric(FLERR, arg[3], false, lmp);
  if (maxc < 1 || maxc > 1000)
    error->all(FLERR, "Fix {}: contact slots per atom = {} must be in 1..1000", style, maxc);

  restart_peratom = 1;
  create_attribute = 1;
  scalar_flag = 1;    // the most contact slots in use on one atom (all ranks)
  global_freq = 1;
  extscalar = 0;

  width = maxc * (2 + NC);
  maxexchange = width;    // Comm::exchange sizes its buffers from this

  grow_arrays(atom->nmax);
  atom->add_callback(Atom::GROW);
  atom->add_callback(Atom::RESTART);
}

FixContactState::~FixContactState()
{
  atom->delete_callback(id, Atom::GROW);
  atom->delete_callback(id, Atom::RESTART);
  memory->destroy(cs);
}

int FixContactState::setmask()
{
  return 0;
}

int FixContactState::claim(int i, tagint partner, bigint since)
{
  double *row = cs[i];
  const double p = static_cast<double>(partner);
  const double s = static_cast<double>(since);
  int m_free = -1, used = 1;
  for (int m = 0; m < maxc; m++) {
    if (row[m] == p) {
      m_free = m;
      continue;
    }
    if (row[m] != 0.0 && row[maxc + m] >= s) used++;
    else if (m_free < 0) m_free = m;
  }
  if (m_free < 0) return -1;
  if (used > most) most = used;
  row[m_free] = p;
  return m_free;
}

/* ----------------------------------------------------------------------
   per-atom callbacks
------------------------------------------------------------------------- */

void FixContactState::grow_arrays(int nmax)
{
  memory->grow(cs, nmax, width, "burgers/contact/state:cs");
  for (int i = nmax_alloc; i < nmax; i++) memset(cs[i], 0, sizeof(double) * width);
  if (nmax > nmax_alloc) nmax_alloc = nmax;
}

void FixContactState::copy_arrays(int i, int j, int /*delflag*/)
{
  memcpy(cs[j], cs[i], sizeof(double) * width);
}

void FixContactState::set_arrays(int i)
{
  memset(cs[i], 0, sizeof(double) * width);
}

int FixContactState::pack_exchange(int i, double *buf)
{
  memcpy(buf, cs[i], sizeof(double) * width);
  return width;
}

int FixContactState::unpack_exchange(int nlocal, double *buf)
{
  memcpy(cs[nlocal], buf, sizeof(double) * width);
  return width;
}

// restart record: [length, maxc, row]; a restart written with another maxc is read slot by slot
int FixContactState::pack_restart(int i, double *buf)
{
  buf[0] = width + 2;
  buf[1] = maxc;
  memcpy(buf + 2, cs[i], sizeof(double) * width);
  return width + 2;
}

void FixContactState::unpack_restart(int nlocal, int nth)
{
  double **extra = atom->extra;
  int m = 0;
  for (int k = 0; k < nth; k++) m += static_cast<int>(extra[nlocal][m]);
  const double *rec = &extra[nlocal][m];
  const int maxc_old = static_cast<int>(rec[1]);
  const double *row = rec + 2;
  double *dst = cs[nlocal];
  memset(dst, 0, sizeof(double) * width);
  // keep the slots in use; a smaller store drops the rest (with a warning on the first atom)
  int n = 0;
  for (int k = 0; k < maxc_old; k++) {
    if (row[k] == 0.0) continue;
    if (n == maxc) {
      error->warning(FLERR, "Fix {}: atom {} had more contacts in the restart than the {} "
                     "slots now asked for; the rest are dropped", style, atom->tag[nlocal], maxc);
      break;
    }
    dst[n] = row[k];
    dst[maxc + n] = row[maxc_old + k];
    memcpy(dst + 2 * maxc + n * NC, row + 2 * maxc_old + k * NC, sizeof(double) * NC);
    n++;
  }
}

int FixContactState::size_restart(int /*i*/)
{
  return width + 2;
}

int FixContactState::maxsize_restart()
{
  return width + 2;
}

double FixContactState::compute_scalar()
{
  int all = 0;
  MPI_Allreduce(&most, &all, 1, MPI_INT, MPI_MAX, world);
  return all;
}

double FixContactState::memory_usage()
{
  return static_cast<double>(nmax_alloc) * width * sizeof(double);
}
