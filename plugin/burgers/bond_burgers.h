/* lmpdem: bond style burgers -- Burger's viscoelastic body (normal and shear) in parallel
   with a linear parallel bond, with breakage. Part of lmpdem, GPL-2.0-or-later.
   See docs/bond_burgers.md. */

#ifndef LMPDEM_BOND_BURGERS_H
#define LMPDEM_BOND_BURGERS_H

#include "bond.h"

namespace LAMMPS_NS {

class FixBurgersState;
class PairBurgersContact;
struct BurgersBondRef;
struct BurgersType;

class BondBurgers : public Bond {
 public:
  BondBurgers(class LAMMPS *);
  ~BondBurgers() override;
  void compute(int, int) override;
  void settings(int, char **) override;
  void coeff(int, char **) override;
  void init_style() override;
  double equilibrium_distance(int) override;
  void write_restart(FILE *) override;
  void read_restart(FILE *) override;
  void write_data(FILE *) override;
  double single(int, double, int, int, double &) override;
  double memory_usage() override;

  enum { NCOEFF = 13, NEXTRA = 16 };

  // what one call of compute() hands to the per-bond code
  struct Kernel {
    const double *x, *v, *omega;    // per-atom xyz triples
    double *f, *torque;
    const double *radius;
    int nlocal, newton_bond, eflag;
    int **bondlist;
    bool advance;                   // not the setup of a run: advance the state
    double *bstate;                 // the working copy (FixBurgersState)
    const BurgersBondRef *bref;
    const BurgersType *tc;          // per-type constants
    double dt;
  };

 protected:
  // coeff[k][type], k in the order of the bond_coeff command
  double *coeff_[NCOEFF];
  FixBurgersState *store;
  PairBurgersContact *contact;    // pair style burgers/contact, which takes over broken bonds

  void allocate();
  BurgersType *tc_;    // per-type constants of the step, see set_type_constants()
  int ntc_;            // entries of tc_
  double tc_dt_;       // time step tc_ was computed for (< 0: stale)
  void set_type_constants(double dt);

  void bond_step(const Kernel &, int nb);    // one bond, every case
  int lanes_;    // widest lanes path compute() takes: 1, 2 or 4
  int lanes_available();
  void break_in_lists(const BurgersBondRef &);
  double bond_energy(int type, const double *s, double area, double inertia) const;
};

}    // namespace LAMMPS_NS

#endif
