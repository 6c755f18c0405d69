// Shared helpers of reglab's plugins: version check, config parsing, control reading.

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "reglab_plugins.h"

// The MuJoCo the library is built for: the headers' version.  Overridable only
// so the tests can build a library that claims another version and check that
// it is refused.
#ifndef REGLAB_BUILT_AGAINST
#define REGLAB_BUILT_AGAINST mjVERSION_HEADER
#endif

int reglab_plugins_mujoco_version(void) { return REGLAB_BUILT_AGAINST; }

static void version_text(int version, char* text, int size) {
  snprintf(text, size, "%d.%d.%d", version / 1000000, (version / 1000) % 1000, version % 1000);
}

int reglab_version_ok(const char* plugin) {
  if (mj_version() == REGLAB_BUILT_AGAINST) {
    return 1;
  }
  char built[32], running[32];
  version_text(REGLAB_BUILT_AGAINST, built, sizeof(built));
  version_text(mj_version(), running, sizeof(running));
  mju_warning("%s was built against MuJoCo %s but is loaded into MuJoCo %s; rebuild reglab's plugins "
              "(make, or pip install .) against the MuJoCo you run",
              plugin, built, running);
  return 0;
}

static void describe_range(char* text, int size, mjtNum low, mjtNum high, int low_open) {
  if (isinf(high)) {
    snprintf(text, size, "a number %s %g", low_open ? ">" : ">=", low);
  } else {
    snprintf(text, size, "a number in %s%g, %g]", low_open ? "(" : "[", low, high);
  }
}

int reglab_config_number(const mjModel* m, int instance, const char* plugin,
                         const char* key, mjtNum low, mjtNum high, int low_open,
                         mjtNum* out) {
  char accepted[96];
  describe_range(accepted, sizeof(accepted), low, high, low_open);
  const char* text = mj_getPluginConfig(m, instance, key);
  if (text == NULL || text[0] == '\0') {
    mju_warning("%s: config key '%s' is missing; give %s", plugin, key, accepted);
    return -1;
  }
  char* end = NULL;
  mjtNum value = strtod(text, &end);
  while (end && (*end == ' ' || *end == '\t')) {
    end++;
  }
  if (end == text || (end && *end != '\0') || !isfinite(value)) {
    mju_warning("%s: config key '%s' = '%s' is not a number; give %s", plugin, key, text, accepted);
    return -1;
  }
  if (value < low || (low_open && value == low) || value > high) {
    mju_warning("%s: config key '%s' = %g is out of range; give %s", plugin, key, value, accepted);
    return -1;
  }
  *out = value;
  return 0;
}

// Control j of actuator id, read and clamped the way mj_fwdActuation reads and
// clamps a native actuator's control into its local copy.  A NaN passes the
// clamp unchanged (every comparison with it is false), so the check after it
// still sees it.
static mjtNum actuator_control(const mjModel* m, const mjData* d, int id, int j) {
  mjtNum u;
  if (m->actuator_delay[id] > 0) {
    mjtNum buffer[1];
    const mjtNum* read = mj_readCtrl(m, d, id, d->time, buffer, -1);
    u = read ? read[0] : buffer[0];
  } else {
    u = d->ctrl[m->actuator_ctrladr[id] + j];
  }
  if (m->actuator_ctrllimited[id] && !(m->opt.disableflags & mjDSBL_CLAMPCTRL)) {
    const mjtNum* range = m->actuator_ctrlrange + 2 * id;
    u = u < range[0] ? range[0] : (u > range[1] ? range[1] : u);
  }
  return u;
}

// NaN: MuJoCo 4.0.1, given a bad control on any actuator (checked after the
// clamp, so +-inf on a limited actuator is not bad), warns mjWARN_BADCTRL and
// zeroes its whole local copy of ctrl for that evaluation: every native
// actuator then acts as if its control were 0 (a delayed one included; d->ctrl
// keeps the NaN, and the next evaluation checks again).  The plugins do the same
// so that a plugin actuator next to native ones behaves as they do; the check
// runs over the whole model, since the engine's does.
static int any_control_bad(const mjModel* m, const mjData* d) {
  for (int id = 0; id < m->nactuator; id++) {
    int count = m->actuator_delay[id] > 0 ? 1 : m->actuator_ctrlnum[id];
    for (int j = 0; j < count; j++) {
      if (mju_isBad(actuator_control(m, d, id, j))) {
        return 1;
      }
    }
  }
  return 0;
}

int reglab_read_controls(const mjModel* m, const mjData* d, const int* ids, int n, mjtNum* u) {
  int bad = any_control_bad(m, d);
  for (int k = 0; k < n; k++) {
    u[k] = bad ? 0 : actuator_control(m, d, ids[k], 0);
  }
  return bad;
}

// Only for the test of out-of-memory handling: a library built with
// -DREGLAB_TEST_OUT_OF_MEMORY gets NULL for every block of plugin data.
#ifdef REGLAB_TEST_OUT_OF_MEMORY
static void* plugin_malloc(size_t size) {
  (void)size;
  return NULL;
}
#else
#define plugin_malloc malloc
#endif

// The block configured from m, its ReglabBlock filled in; -1 after a warning when refused.
static int configure_block(const mjModel* m, int instance, void* block, ReglabConfigure configure,
                           const char* plugin) {
  ReglabBlock* head = (ReglabBlock*)block;
  if (configure(m, instance, block)) {
    return -1;
  }
  head->bad = 0;
  return reglab_config_source_set(&head->source, m, instance, plugin);
}

int reglab_init_block(const mjModel* m, mjData* d, int instance, size_t size, ReglabConfigure configure,
                      const char* plugin) {
  if (!reglab_version_ok(plugin)) {
    return -1;
  }
  void* block = plugin_malloc(size);
  if (!block) {
    // init's way to fail: MuJoCo frees the half-made mjData and raises
    // mju_error ("plugin->init failed"), after this line says why.
    mju_warning("%s: out of memory allocating its %zu bytes of plugin data", plugin, size);
    return -1;
  }
  memset(block, 0, size);
  if (configure_block(m, instance, block, configure, plugin)) {
    free(block);
    return -1;
  }
  d->plugin_data[instance] = (uintptr_t)block;
  return 0;
}

void* reglab_block_for(const mjModel* m, mjData* d, int instance, ReglabConfigure configure, const char* plugin) {
  ReglabBlock* head = (ReglabBlock*)d->plugin_data[instance];
  if (!reglab_config_source_is(&head->source, m, instance)) {
    if (configure_block(m, instance, head, configure, plugin)) {
      head->bad = 1;
      if (reglab_config_source_set(&head->source, m, instance, plugin)) {
        head->source.size = -1;  // never matches: try again, and warn again, next time
      }
    }
  }
  return head->bad ? NULL : head;
}

void reglab_free_plugin_data(mjData* d, int instance) {
  free((void*)d->plugin_data[instance]);
  d->plugin_data[instance] = 0;
}

void reglab_copy_plugin_data(mjData* dest, const mjData* src, int instance, size_t size, const char* plugin) {
  // mj_copyData hands this callback a dest that still holds its own
  // plugin_data pointers (it saves them before copying the buffer and restores
  // them after), so dest already owns a block of this size, from its init or
  // an earlier copy: overwrite it in place.  Storing a fresh block here, as
  // this did before, leaked dest's old one on every copy.
  const void* from = (const void*)src->plugin_data[instance];
  void* to = (void*)dest->plugin_data[instance];
  if (to == from) {
    return;  // mj_copyData(d, m, d): nothing to copy, and memcpy onto itself is undefined
  }
  if (!to) {
    // Not expected (every mjData's init allocates one), but act_dot would
    // dereference a NULL block: allocate, and fail loudly when that fails.
    to = plugin_malloc(size);
    if (!to) {
      mju_error("%s: out of memory copying its %zu bytes of plugin data", plugin, size);
      return;
    }
    dest->plugin_data[instance] = (uintptr_t)to;
  }
  memcpy(to, from, size);
}

static int config_text(const mjModel* m, int instance, const char** text) {
  int start = m->plugin_attradr[instance];
  int end = instance + 1 < m->nplugin ? m->plugin_attradr[instance + 1] : (int)m->npluginattr;
  *text = m->plugin_attr + start;
  return end - start;
}

int reglab_config_source_set(ReglabConfigSource* source, const mjModel* m, int instance, const char* plugin) {
  const char* text;
  int size = config_text(m, instance, &text);
  if (size < 0 || size > REGLAB_CONFIG_TEXT_MAX) {
    mju_warning("%s: its config text is %d bytes long; at most %d are accepted", plugin, size,
                REGLAB_CONFIG_TEXT_MAX);
    return -1;
  }
  source->model = m;
  source->size = size;
  memcpy(source->text, text, size);
  return 0;
}

int reglab_config_source_is(const ReglabConfigSource* source, const mjModel* m, int instance) {
  if (source->model != m) {
    return 0;
  }
  const char* text;
  int size = config_text(m, instance, &text);
  return size == source->size && memcmp(text, source->text, size) == 0;
}

int reglab_instance_actuators(const mjModel* m, int instance, int* ids, int max) {
  int count = 0;
  for (int i = 0; i < m->nu; i++) {
    if (m->actuator_plugin[i] == instance) {
      if (count < max) {
        ids[count] = i;
      }
      count++;
    }
  }
  return count;
}

mjPLUGIN_LIB_INIT(reglab_plugins) {
  // A library built against another MuJoCo registers nothing: every model
  // that names its plugins then fails to compile, after this warning.
  if (!reglab_version_ok("reglab's plugin library")) {
    return;
  }
  reglab_register_fourtank();
  reglab_register_dcmotor();
}
