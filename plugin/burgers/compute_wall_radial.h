/* lmpdem: compute style wall/radial, the outward radial force a group's particles put on a
   cylindrical wall about an axis parallel to z, summed from a wall fix's per-atom forces.
   Part of lmpdem, GPL-2.0-or-later. Written for lmpdem; uses only the headers the lammps wheel
   ships. */

#ifndef LMPDEM_COMPUTE_WALL_RADIAL_H
#define LMPDEM_COMPUTE_WALL_RADIAL_H

#include "compute.h"

#include <string>

namespace LAMMPS_NS {

// compute ID group-ID wall/radial fix-ID xc yc
//   fix-ID: a wall fix whose per-atom array holds the wall's force on each particle in its
//           columns 2-4 (fx fy fz), as fix wall/gran/region ... contacts does
//   xc yc:  the axis of the cylinder (parallel to z)
// Global scalar (extensive): sum over the group's particles of -(f . d) / |d|, d the particle
// centre's offset from the axis in x and y: the force the particles push the wall outward with.
class ComputeWallRadial : public Compute {
 public:
  ComputeWallRadial(class LAMMPS *, int, char **);
  void init() override;
  double compute_scalar() override;

 private:
  std::string fix_id;
  class Fix *wall;
  double xc, yc;
};

}    // namespace LAMMPS_NS

#endif
