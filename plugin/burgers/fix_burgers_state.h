/* lmpdem: per-bond state of bond style burgers: a per-atom store that migrates with the atoms
   and a compact working copy ordered like neighbor->bondlist. Part of lmpdem,
   GPL-2.0-or-later. Written for lmpdem; uses only the headers the lammps wheel ships. */

#ifndef LMPDEM_FIX_BURGERS_STATE_H
#define LMPDEM_FIX_BURGERS_STATE_H

#include "fix.h"
#include "neighbor.h"

#include <vector>

namespace LAMMPS_NS {

// Layout of one bond slot (doubles) of the per-atom store, see docs/bond_burgers.md.
// This is also the layout of the restart files.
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

// Layout of one record of the per-bond working copy: a slot without its TAG.
namespace BurgersBond {
  enum {
    STATUS = BurgersSlot::STATUS - 1,
    RPREV = BurgersSlot::RPREV - 1,
    NPREV = BurgersSlot::NPREV - 1,
    FNB = BurgersSlot::FNB - 1,
    UKN = BurgersSlot::UKN - 1,
    FSB = BurgersSlot::FSB - 1,
    UKS = BurgersSlot::UKS - 1,
    FNP = BurgersSlot::FNP - 1,
    FSP = BurgersSlot::FSP - 1,
    MB = BurgersSlot::MB - 1,
    MT = BurgersSlot::MT - 1,
    NB = BurgersSlot::NS - 1    // doubles per record
  };

  // The working copy is laid out in blocks of BLOCK records, field by field: field k of
  // record n is at bstate[(n / BLOCK) * NB * BLOCK + k * BLOCK + n % BLOCK], so the kernel reads
  // and writes a field of four consecutive bonds as one vector. at(base, n) points at field 0
  // of record n; its field k is at(base, n)[k * BLOCK].
  constexpr int BLOCK = 4;
  inline double *at(double *base, bigint n)
  {
    return base + (n / BLOCK) * (NB * BLOCK) + n % BLOCK;
  }
  inline const double *at(const double *base, bigint n)
  {
    return base + (n / BLOCK) * (NB * BLOCK) + n % BLOCK;
  }
  // record n copied out of / into the blocked layout, as NB consecutive doubles
  inline void get(const double *base, bigint n, double *rec)
  {
    const double *p = at(base, n);
    for (int k = 0; k < NB; k++) rec[k] = p[k * BLOCK];
  }
  inline void put(double *base, bigint n, const double *rec)
  {
    double *p = at(base, n);
    for (int k = 0; k < NB; k++) p[k * BLOCK] = rec[k];
  }
  inline void zero(double *base, bigint n)
  {
    double *p = at(base, n);
    for (int k = 0; k < NB; k++) p[k * BLOCK] = 0.0;
  }
  // doubles to hold n records
  inline bigint doubles_for(bigint n) { return (n + BLOCK - 1) / BLOCK * BLOCK * NB; }
}

// one entry of neighbor->bondlist as the bond style sees it
struct BurgersBondRef {
  int ia, ib;        // local indices, ia = the lower atom ID
  int ma, mb;        // slot of the bond in ia's / ib's bond list, -1 if not owned or not held
  tagint ta, tb;     // atom IDs of ia and ib
};

class FixBurgersState : public Fix {
 public:
  FixBurgersState(class LAMMPS *, int, char **);
  ~FixBurgersState() override;
  int setmask() override;
  void post_run() override;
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

  // make the working copy match the current neighbor->bondlist (cheap test, call every step)
  inline void ensure_current();
  // copy of the state of the bond of owned atom i with atom ID partner, in slot layout;
  // false if atom i holds no such bond
  bool lookup(int i, tagint partner, double *slot) const;
  // write the working-copy records of owned atom i into its slots of the per-atom store
  void gather_atom(int i);

  double **state;    // state[i][m*NS + k]: slot m of owned atom i (migrates, restarts)
  int maxbond;       // slots per atom
  int width;         // maxbond * NS
  double nbroken;    // bonds broken on this rank (counted once per bond)

  // working copy, valid while 'live': record n belongs to neighbor->bondlist[n]
  double *bstate;            // record n: BurgersBond::at(bstate, n), blocked layout
  BurgersBondRef *bref;      // bref[n]
  int nbstate;               // records in use (= neighbor->nbondlist when built)
  bool live;                 // working copy is newer than the per-atom store

 private:
  int nmax_alloc;
  int maxbstate;              // room in bstate, bref, bstate_old and bref_old
  double *bstate_old;          // the previous working copy, while a new one is built
  BurgersBondRef *bref_old;
  int nbstate_old;
  bigint stamp;       // neighbor->lastcall when the working copy was built
  int **slot2bond;    // slot2bond[i][m]: record of slot m of owned atom i, or -1
  std::vector<int> source;    // scatter(): where record n comes from

  void scatter(bool from_live);
  void gather();
  void clear_map(int i);
  int find_old(int i, int m, tagint ta, tagint tb) const;
};

inline void FixBurgersState::ensure_current()
{
  if (!live) scatter(false);
  else if (stamp != neighbor->lastcall || nbstate != neighbor->nbondlist) scatter(true);
}

}    // namespace LAMMPS_NS

#endif
