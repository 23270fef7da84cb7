/* lmpdem: per-atom store of the per-bond state of bond style burgers.
   Part of lmpdem, GPL-2.0-or-later. Written for lmpdem; uses only the headers the
   lammps wheel ships. */

#ifndef LMPDEM_FIX_BURGERS_STATE_H
#define LMPDEM_FIX_BURGERS_STATE_H

#include "fix.h"

namespace LAMMPS_NS {

// Layout of one bond slot (doubles), see docs/bond_burgers.md.
namespace BurgersSlot {
  enum {
    TAG = 0,      // partner atom ID (0 = slot unused)
    STATUS = 1,   // 0 fresh, 1 active, 2 broken
    RPREV = 2,    // bond length at the end of the last step
    NPREV = 3,    // 3: unit vector lower-ID atom <- higher-ID atom, last step
    FNB = 6,      // Burger's normal force (compression > 0)
    UKN = 7,      // Kelvin normal displacement
    FSB = 8,      // 3: Burger's shear force vector
    UKS = 11,     // 3: Kelvin shear displacement vector
    FNP = 14,     // parallel-bond normal force
    FSP = 15,     // 3: parallel-bond shear force vector
    MB = 18,      // 3: parallel-bond bending moment vector
    MT = 21,      // parallel-bond twisting moment (about the bond axis)
    NS = 22       // doubles per slot
  };
}

class FixBurgersState : public Fix {
 public:
  FixBurgersState(class LAMMPS *, int, char **);
  ~FixBurgersState() override;
  int setmask() override;
  void grow_arrays(int) override;
  void copy_arrays(int, int, int) override;
  void set_arrays(int) override;
  int pack_exchange(int, double *) override;
  int unpack_exchange(int, double *) override;
  int pack_restart(int, double *) override;
  void unpack_restart(int, int) override;
  int size_restart(int) override;
  int maxsize_restart() override;
  double compute_scalar() override;
  double memory_usage() override;

  double **state;    // state[i][m*NS + k]: slot m of owned atom i
  int maxbond;       // slots per atom
  int width;         // maxbond * NS
  double nbroken;    // bonds broken on this rank (counted once per bond)

 private:
  int nmax_alloc;
};

}    // namespace LAMMPS_NS

#endif
