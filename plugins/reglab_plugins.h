// reglab's MuJoCo engine plugins: shared helpers.
//
// Both plugins are actuator plugins whose ODE states live in mjData.act, so
// MuJoCo integrates them like any other state, mjd_transitionFD and
// mujoco.rollout work unchanged, and mj_copyData copies them.  The engine
// neither clamps a plugin actuator's control to its ctrlrange nor applies its
// delay (the plugin reads d->ctrl, not the engine's checked copy):
// reglab_read_controls() does both, and MuJoCo's check for bad controls.

#ifndef REGLAB_PLUGINS_H_
#define REGLAB_PLUGINS_H_

#include <stddef.h>

#include <mujoco/mujoco.h>

// The MuJoCo version the library was compiled against (mjVERSION_HEADER, e.g.
// 4000001 for 4.0.1); exported so a loader can refuse a mismatch before
// registering anything.
int reglab_plugins_mujoco_version(void);

// Nonzero if the running MuJoCo is the one this library was compiled
// against; otherwise issues a warning naming both versions.
int reglab_version_ok(const char* plugin);

// Read the numeric config attribute `key` of `instance` into *out, checking
// low <= value <= high (low excluded when low_open).  On failure issues a
// warning naming the plugin, the key and the accepted range, and returns -1.
int reglab_config_number(const mjModel* m, int instance, const char* plugin,
                         const char* key, mjtNum low, mjtNum high, int low_open,
                         mjtNum* out);

// The controls of the `n` actuators `ids` as MuJoCo's own actuators see them
// now, written to u: read through the delay buffer (mj_readCtrl) when there is
// one, and clamped to ctrlrange when ctrllimited (unless the clampctrl flag is
// disabled), so +-inf acts as the range's end.  Then, exactly like the engine's
// check of native controls: if any control of the model is still bad (NaN, or
// beyond +-mjMAXVAL: mju_isBad), every control is 0 for this evaluation.  The
// engine itself issues mjWARN_BADCTRL for it and leaves d->ctrl as it is.
// Returns 1 when the controls were bad, else 0.
int reglab_read_controls(const mjModel* m, const mjData* d, const int* ids, int n, mjtNum* u);

// The actuators driven by plugin `instance`, in declaration order: writes up
// to `max` ids to `ids` and returns how many there are.
int reglab_instance_actuators(const mjModel* m, int instance, int* ids, int max);

// free: release an instance's block of plugin data (destroy).  copy: make
// dest's block equal src's, in place (mj_copyData copies plugin_state but keeps
// dest's own plugin_data pointers).
void reglab_free_plugin_data(mjData* d, int instance);
void reglab_copy_plugin_data(mjData* dest, const mjData* src, int instance, size_t size, const char* plugin);

// Which model's config a block of plugin data was made from.  MuJoCo makes the
// block once per mjData (init), from the model the mjData was made for; but an
// mjData may later be stepped with another model of the same structure:
// mujoco.batch.Batch.set_models() and mujoco.rollout step one mjData per member
// with each member's own model.  A plugin therefore checks, before it uses its
// block, that the block was made from the model it is handed (the same model
// and the same config text) and reconfigures from that model when not.
#define REGLAB_CONFIG_TEXT_MAX 1024
typedef struct {
  const mjModel* model;  // the model the block was configured from
  int size;              // bytes of its config text
  char text[REGLAB_CONFIG_TEXT_MAX];  // the instance's config attributes, as stored in the model
} ReglabConfigSource;

// Record m's config of instance in *source; returns -1 after a warning when
// the config text is longer than REGLAB_CONFIG_TEXT_MAX.
int reglab_config_source_set(ReglabConfigSource* source, const mjModel* m, int instance, const char* plugin);
// 1 when *source was recorded from m's config of instance (same model, same
// text: a model freed and another made at its address is caught by the text).
int reglab_config_source_is(const ReglabConfigSource* source, const mjModel* m, int instance);

// A plugin's configuration lives as a malloc'd block in d->plugin_data[instance],
// one per mjData, made by init.  Every plugin's block begins with a ReglabBlock:
// whether the model it was last configured from was refused, and which model
// and config text that was.
typedef struct {
  int bad;                    // that model's config was refused: the plugin's outputs are NaN
  ReglabConfigSource source;  // the model the block was configured from
} ReglabBlock;

// A plugin's parser: instance's config of m into `block` (a plugin's own struct,
// whose first member is a ReglabBlock); 0, or -1 after a warning saying why.
typedef int (*ReglabConfigure)(const mjModel* m, int instance, void* block);

// init: check the MuJoCo version, allocate a block of `size` bytes and configure
// it from m.  Returns -1 after a warning when the version differs, the config is
// refused or memory runs out; MuJoCo then refuses the model or the mjData with
// "plugin->init failed".
int reglab_init_block(const mjModel* m, mjData* d, int instance, size_t size, ReglabConfigure configure,
                      const char* plugin);

// The instance's block, configured from m (the model being stepped: see
// ReglabConfigSource), reconfigured first when it was made from another model;
// NULL when m's config is refused (said once per model, by a warning).
void* reglab_block_for(const mjModel* m, mjData* d, int instance, ReglabConfigure configure, const char* plugin);

void reglab_register_fourtank(void);
void reglab_register_dcmotor(void);

#endif  // REGLAB_PLUGINS_H_
