/* lmpdem: per-contact state of pair style burgers/contact: a per-atom store of contact slots
   that migrates with the atoms and is written to restart files. Part of lmpdem,
   GPL-2.0-or-later. Written for lmpdem; uses only the headers the lammps wheel ships (the
   wheel has no fix_neigh_history.h). See docs/contact_burgers.md. */

#ifndef LMPDEM_FIX_CONTACT_STATE_H
#define LMPDEM_FIX_CONTACT_STATE_H

#include "fix.h"

namespace LAMMPS_NS {

// Layout of the state of one contact slot (doubles); the per-atom row of the store is
// [maxc partner IDs][maxc step stamps][maxc x NC state]. Also the layout of restart files.
namespace ContactSlot {
  enum {
    FN = 0,       // normal force (compression > 0); Burger's model only (the slip model's
                  // normal force follows from the overlap)
    UKN = 1,      // Kelvin normal displacement (Burger's)
    FS = 2,       // 3: shear force vector (the resistance: the force on the lower-ID atom is -FS)
    UKS = 5,      // 3: Kelvin shear displacement vector (Burger's)
    NPREV = 8,    // 3: unit vector lower-ID atom <- higher-ID atom at the last step
    RPREV = 11,   // centre distance at the last step
    NC = 12       // doubles per slot
  };
}

class FixContactState : public Fix {
 public:
  FixContactState(class LAMMPS *, int, char **);
  ~FixContactState() override;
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

  // the slot of owned atom i holding its contact with atom ID partner that was advanced at
  // step 'since' or later, or -1
  inline int find(int i, tagint partner, bigint since) const
  {
    const double *row = cs[i];
    const double p = static_cast<double>(partner);
    for (int m = 0; m < maxc; m++)
      if (row[m] == p) return (row[maxc + m] >= static_cast<double>(since)) ? m : -1;
    return -1;
  }
  // a slot of owned atom i for a new contact with atom ID partner: the one it held, else a
  // free one (never used, or not advanced at step 'since' or later); -1 if all are in use
  int claim(int i, tagint partner, bigint since);
  inline double *slot(int i, int m) { return cs[i] + 2 * maxc + m * ContactSlot::NC; }
  inline void stamp(int i, int m, bigint step) { cs[i][maxc + m] = static_cast<double>(step); }

  double **cs;       // cs[i]: the row of owned atom i (migrates, restarts)
  int maxc;          // contact slots per atom
  int width;         // doubles per row: maxc * (2 + NC)
  int most;          // the most slots in use on one atom of this rank so far

 private:
  int nmax_alloc;
};

}    // namespace LAMMPS_NS

#endif
