/* lmpdem: compute style wall/radial (see compute_wall_radial.h). Part of lmpdem,
   GPL-2.0-or-later. */

#include "compute_wall_radial.h"

#include "atom.h"
#include "error.h"
#include "fix.h"
#include "modify.h"
#include "update.h"
#include "utils.h"

#include <cmath>
#include <mpi.h>

using namespace LAMMPS_NS;

ComputeWallRadial::ComputeWallRadial(LAMMPS *lmp, int narg, char **arg) :
    Compute(lmp, narg, arg), wall(nullptr), xc(0.0), yc(0.0)
{
  if (narg != 6)
    error->all(FLERR, "compute wall/radial takes: compute ID group-ID wall/radial fix-ID xc yc "
               "(got {} arguments after the style, want 3)", narg - 3);
  fix_id = arg[3];
  xc = utils::numeric(FLERR, arg[4], false, lmp);
  yc = utils::numeric(FLERR, arg[5], false, lmp);
  scalar_flag = 1;
  extscalar = 1;
}

void ComputeWallRadial::init()
{
  wall = modify->get_fix_by_id(fix_id);
  if (!wall)
    error->all(FLERR, "compute wall/radial: no fix with ID {}; define the wall fix first",
               fix_id);
  if (!wall->peratom_flag || wall->size_peratom_cols < 4)
    error->all(FLERR, "compute wall/radial: fix {} ({}) has no per-atom array with the wall "
               "force in columns 2-4; give fix wall/gran/region the contacts keyword",
               fix_id, wall->style);
}

double ComputeWallRadial::compute_scalar()
{
  invoked_scalar = update->ntimestep;
  if (update->ntimestep % wall->peratom_freq)
    error->all(FLERR, "compute wall/radial: fix {} does not hold its per-atom forces on step {} "
               "(it writes them every {} steps)", fix_id, update->ntimestep,
               wall->peratom_freq);
  double **x = atom->x;
  double **f = wall->array_atom;
  int *mask = atom->mask;
  double one = 0.0;
  for (int i = 0; i < atom->nlocal; i++) {
    if (!(mask[i] & groupbit)) continue;
    const double dx = x[i][0] - xc;
    const double dy = x[i][1] - yc;
    one += -(f[i][1] * dx + f[i][2] * dy) / std::sqrt(dx * dx + dy * dy + 1e-30);
  }
  MPI_Allreduce(&one, &scalar, 1, MPI_DOUBLE, MPI_SUM, world);
  return scalar;
}
