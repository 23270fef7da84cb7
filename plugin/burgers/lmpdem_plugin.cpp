/* lmpdem: LAMMPS plugin entry point registering bond style burgers, pair style
   burgers/contact, their internal state fixes and compute style wall/radial. Part of lmpdem,
   GPL-2.0-or-later.

   The wheel does not ship LAMMPS's plugin header, so the registration record is declared
   here with the field order LAMMPS's plugin loader expects. */

#include "bond_burgers.h"
#include "compute_wall_radial.h"
#include "fix_burgers_state.h"
#include "fix_contact_state.h"
#include "pair_burgers_contact.h"

#include "lammps.h"

using namespace LAMMPS_NS;

extern "C" {
typedef void *(lmpdem_factory1)(void *);
typedef void *(lmpdem_factory2)(void *, int, char **);
struct lmpdem_plugin_record {
  const char *version;
  const char *style;
  const char *name;
  const char *info;
  const char *author;
  union {
    lmpdem_factory1 *one_arg;
    lmpdem_factory2 *three_arg;
  } creator;
  void *handle;
};
typedef void (*lmpdem_register_fn)(lmpdem_plugin_record *, void *);
}

static Bond *make_bond_burgers(LAMMPS *lmp)
{
  return new BondBurgers(lmp);
}

static Pair *make_pair_burgers_contact(LAMMPS *lmp)
{
  return new PairBurgersContact(lmp);
}

static Compute *make_compute_wall_radial(LAMMPS *lmp, int narg, char **arg)
{
  return new ComputeWallRadial(lmp, narg, arg);
}

static Fix *make_fix_contact_state(LAMMPS *lmp, int narg, char **arg)
{
  return new FixContactState(lmp, narg, arg);
}

static Fix *make_fix_burgers_state(LAMMPS *lmp, int narg, char **arg)
{
  return new FixBurgersState(lmp, narg, arg);
}

extern "C" __attribute__((visibility("default"))) void lammpsplugin_init(void *lmp, void *handle,
                                                                          void *regfunc)
{
  auto reg = reinterpret_cast<lmpdem_register_fn>(regfunc);
  // the loader compares this string with the running LAMMPS's version and only warns
  const char *version = static_cast<LAMMPS *>(lmp)->version;

  lmpdem_plugin_record rec;
  rec.version = version;
  rec.style = "bond";
  rec.name = "burgers";
  rec.info = "lmpdem Burger's viscoelastic parallel bond";
  rec.author = "lmpdem";
  rec.creator.one_arg = reinterpret_cast<lmpdem_factory1 *>(&make_bond_burgers);
  rec.handle = handle;
  reg(&rec, lmp);

  lmpdem_plugin_record fix;
  fix.version = version;
  fix.style = "fix";
  fix.name = "burgers/state";
  fix.info = "lmpdem internal per-bond state store of bond style burgers";
  fix.author = "lmpdem";
  fix.creator.three_arg = reinterpret_cast<lmpdem_factory2 *>(&make_fix_burgers_state);
  fix.handle = handle;
  reg(&fix, lmp);

  lmpdem_plugin_record pair = rec;
  pair.style = "pair";
  pair.name = "burgers/contact";
  pair.info = "lmpdem Burger's contact (mortar) and linear slip contact (aggregates)";
  pair.creator.one_arg = reinterpret_cast<lmpdem_factory1 *>(&make_pair_burgers_contact);
  reg(&pair, lmp);

  lmpdem_plugin_record cfix = fix;
  cfix.name = "burgers/contact/state";
  cfix.info = "lmpdem internal per-contact state store of pair style burgers/contact";
  cfix.creator.three_arg = reinterpret_cast<lmpdem_factory2 *>(&make_fix_contact_state);
  reg(&cfix, lmp);

  lmpdem_plugin_record wall = fix;
  wall.style = "compute";
  wall.name = "wall/radial";
  wall.info = "lmpdem radial force on a cylindrical wall from a wall fix's per-atom forces";
  wall.creator.three_arg = reinterpret_cast<lmpdem_factory2 *>(&make_compute_wall_radial);
  reg(&wall, lmp);
}
