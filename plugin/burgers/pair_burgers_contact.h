/* lmpdem: pair style burgers/contact -- the method's contact models of an asphalt mixture:
   the Burger's viscoelastic contact (normal compression only, shear with Coulomb slip) for
   mortar-mortar and aggregate-mortar pairs, bonded or not, and PFC's linear slip model for
   aggregate-aggregate pairs. While a burgers bond joins a pair, the bond carries the Burger's
   body and the parallel bond and this style leaves the pair alone; when the bond breaks, its
   Burger's body passes to this style and goes on as a contact. Part of lmpdem,
   GPL-2.0-or-later. See docs/contact_burgers.md. */

#ifndef LMPDEM_PAIR_BURGERS_CONTACT_H
#define LMPDEM_PAIR_BURGERS_CONTACT_H

#include "pair.h"

namespace LAMMPS_NS {

class FixContactState;

class PairBurgersContact : public Pair {
 public:
  PairBurgersContact(class LAMMPS *);
  ~PairBurgersContact() override;
  void compute(int, int) override;
  void settings(int, char **) override;
  void coeff(int, char **) override;
  void init_style() override;
  double init_one(int, int) override;
  int pack_forward_comm(int, int *, double *, int, int *) override;
  void unpack_forward_comm(int, int, double *) override;
  double memory_usage() override;

  // a burgers bond between atoms ia (the lower atom ID) and ib, at distance r, broke at this
  // step; s is its state (BurgersBond layout). If the pair's model is burgers and the spheres
  // overlap, its Burger's body becomes the pair's contact: returns true and the normal force
  // fn and shear resistance fs the contact carries at this step (no tension, Coulomb cap)
  bool take_broken_bond(int ia, int ib, const double *s, double r, double &fn, double *fs);

  enum Model { NONE = 0, BURGERS = 1, SLIP = 2 };

 protected:
  int maxc;                  // contact slots per atom (pair_style argument)
  struct ContactType *ct;    // ct[itype * (ntypes + 1) + jtype]: model and its constants
  int nct;                   // entries of ct
  double *maxrad;            // largest radius of each atom type (neighbour cutoffs)
  FixContactState *store;
  class Fix *fix_rigid;      // rigid bodies: their masses for the slip model's damping
  double *mass_rigid;        // per atom: mass of its rigid body (0 = not in a body)
  int nmax_rigid;
  double tc_dt;              // time step the Burger's constants were set for

  void allocate();
  void set_constants(double dt);
  bool bonded(int i, tagint partner) const;
  [[noreturn]] void full(int i, tagint partner) const;
};

}    // namespace LAMMPS_NS

#endif
