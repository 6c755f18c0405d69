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

mjtNum reglab_read_control(const mjModel* m, const mjData* d, int id) {
  mjtNum buffer[1];
  const mjtNum* read = mj_readCtrl(m, d, id, d->time, buffer, -1);
  mjtNum u = read ? read[0] : buffer[0];
  if (!isfinite(u)) {
    return 0;
  }
  if (m->actuator_ctrllimited[id]) {
    const mjtNum* range = m->actuator_ctrlrange + 2 * id;
    u = u < range[0] ? range[0] : (u > range[1] ? range[1] : u);
  }
  return u;
}

int reglab_store_plugin_data(mjData* d, int instance, const void* config, size_t size, const char* plugin) {
  void* stored = malloc(size);
  if (!stored) {
    mju_warning("%s: out of memory", plugin);
    return -1;
  }
  memcpy(stored, config, size);
  d->plugin_data[instance] = (uintptr_t)stored;
  return 0;
}

void reglab_free_plugin_data(mjData* d, int instance) {
  free((void*)d->plugin_data[instance]);
  d->plugin_data[instance] = 0;
}

void reglab_copy_plugin_data(mjData* dest, const mjData* src, int instance, size_t size) {
  void* copy = malloc(size);
  if (copy) {
    memcpy(copy, (const void*)src->plugin_data[instance], size);
  }
  dest->plugin_data[instance] = (uintptr_t)copy;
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
