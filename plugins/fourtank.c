// reglab.fourtank: the nonlinear four-tank process (Hagernäs 2009, eq. 3.11; Johansson, IEEE TCST 2000).
//
//   dx1/dt = (-a1 sqrt(2 g x1) + a3 sqrt(2 g x3) + gamma1 k1 u1) / A1
//   dx2/dt = (-a2 sqrt(2 g x2) + a4 sqrt(2 g x4) + gamma2 k2 u2) / A2
//   dx3/dt = (-a3 sqrt(2 g x3) + (1 - gamma2) k2 u2) / A3
//   dx4/dt = (-a4 sqrt(2 g x4) + (1 - gamma1) k1 u1) / A4
//
// One instance backs two actuators, pump 1 and pump 2 (in declaration order);
// their actdim must add up to 4 and their act entries hold the levels x1..x4
// in that order.  The units are the config's own (the thesis's set uses
// ratios only; Johansson's uses cm, s, V): any consistent set works.
//
// Levels are water heights: they never go below zero.  The outflow uses
// max(x, 0), so a Runge-Kutta stage that undershoots gives no NaN; an empty
// tank cannot drain further (act_dot is clamped at zero); and advance()
// clamps the integrated levels.  Each pump's actuator_force is its flow k u
// (volume per time), for display; the transmission is a site in the world
// body, so it moves nothing.

#include <math.h>
#include "reglab_plugins.h"

#define PLUGIN_NAME "reglab.fourtank"

typedef struct {
  ReglabBlock head;  // head.bad: the model's config was refused, act_dot and force are NaN
  mjtNum A[4];       // tank cross sections
  mjtNum a[4];       // outlet cross sections
  mjtNum k[2];       // pump gains (flow per volt)
  mjtNum gamma[2];   // valve splits: fraction of pump j's flow into lower tank j
  mjtNum g;          // gravitational acceleration
  int pump[2];       // actuator ids of pump 1 and pump 2
  int actadr;        // first of the four levels in mjData.act
} FourTank;

static const char* kAttributes[] = {"A1", "A2", "A3", "A4", "a1", "a2", "a3",
                                    "a4", "k1", "k2", "gamma1", "gamma2", "g"};

static int fourtank_nstate(const mjModel* m, int instance) { return 0; }

static int fourtank_configure(const mjModel* m, int instance, void* block) {
  FourTank* t = (FourTank*)block;
  static const char* area_keys[] = {"A1", "A2", "A3", "A4"};
  static const char* outlet_keys[] = {"a1", "a2", "a3", "a4"};
  for (int i = 0; i < 4; i++) {
    if (reglab_config_number(m, instance, PLUGIN_NAME, area_keys[i], 0, INFINITY, 1, &t->A[i]) ||
        reglab_config_number(m, instance, PLUGIN_NAME, outlet_keys[i], 0, INFINITY, 0, &t->a[i])) {
      return -1;
    }
  }
  if (reglab_config_number(m, instance, PLUGIN_NAME, "k1", 0, INFINITY, 0, &t->k[0]) ||
      reglab_config_number(m, instance, PLUGIN_NAME, "k2", 0, INFINITY, 0, &t->k[1]) ||
      reglab_config_number(m, instance, PLUGIN_NAME, "gamma1", 0, 1, 0, &t->gamma[0]) ||
      reglab_config_number(m, instance, PLUGIN_NAME, "gamma2", 0, 1, 0, &t->gamma[1]) ||
      reglab_config_number(m, instance, PLUGIN_NAME, "g", 0, INFINITY, 1, &t->g)) {
    return -1;
  }
  int count = reglab_instance_actuators(m, instance, t->pump, 2);
  if (count != 2) {
    mju_warning(PLUGIN_NAME ": one instance drives exactly two actuators (pump 1, pump 2); found %d", count);
    return -1;
  }
  int actnum0 = m->actuator_actnum[t->pump[0]], actnum1 = m->actuator_actnum[t->pump[1]];
  for (int j = 0; j < 2; j++) {
    if (m->actuator_dyntype[t->pump[j]] != mjDYN_NONE) {
      mju_warning(PLUGIN_NAME ": pump %d must have dyntype 'none' (the plugin owns its act entries)", j + 1);
      return -1;
    }
  }
  if (actnum0 + actnum1 != 4) {
    mju_warning(PLUGIN_NAME ": the actdim of its two actuators must add up to 4 (the levels x1..x4); "
                "got %d + %d", actnum0, actnum1);
    return -1;
  }
  t->actadr = actnum0 ? m->actuator_actadr[t->pump[0]] : m->actuator_actadr[t->pump[1]];
  if (actnum0 && actnum1 && m->actuator_actadr[t->pump[1]] != t->actadr + actnum0) {
    mju_warning(PLUGIN_NAME ": the act entries of pump 1 and pump 2 must be consecutive "
                "(declare the two actuators next to each other)");
    return -1;
  }
  return 0;
}

static const FourTank* fourtank_for(const mjModel* m, mjData* d, int instance) {
  return (const FourTank*)reglab_block_for(m, d, instance, fourtank_configure, PLUGIN_NAME);
}

static int fourtank_init(const mjModel* m, mjData* d, int instance) {
  return reglab_init_block(m, d, instance, sizeof(FourTank), fourtank_configure, PLUGIN_NAME);
}

static void fourtank_destroy(mjData* d, int instance) { reglab_free_plugin_data(d, instance); }

static void fourtank_copy(mjData* dest, const mjModel* m, const mjData* src, int instance) {
  reglab_copy_plugin_data(dest, src, instance, sizeof(FourTank), PLUGIN_NAME);
}

static void fourtank_reset(const mjModel* m, mjtNum* plugin_state, void* plugin_data, int instance) {}

static void fourtank_act_dot(const mjModel* m, mjData* d, int instance) {
  const FourTank* t = fourtank_for(m, d, instance);
  if (!t) {
    const FourTank* stale = (const FourTank*)d->plugin_data[instance];
    for (int i = 0; i < 4; i++) {
      d->act_dot[stale->actadr + i] = NAN;  // MuJoCo's instability check then stops the run
    }
    return;
  }
  const mjtNum* x = d->act + t->actadr;
  mjtNum* dx = d->act_dot + t->actadr;
  mjtNum q[4];
  for (int i = 0; i < 4; i++) {
    mjtNum level = x[i] > 0 ? x[i] : 0;
    q[i] = t->a[i] * sqrt(2 * t->g * level);
  }
  mjtNum u[2];
  reglab_read_controls(m, d, t->pump, 2, u);
  mjtNum u1 = u[0], u2 = u[1];
  dx[0] = (-q[0] + q[2] + t->gamma[0] * t->k[0] * u1) / t->A[0];
  dx[1] = (-q[1] + q[3] + t->gamma[1] * t->k[1] * u2) / t->A[1];
  dx[2] = (-q[2] + (1 - t->gamma[1]) * t->k[1] * u2) / t->A[2];
  dx[3] = (-q[3] + (1 - t->gamma[0]) * t->k[0] * u1) / t->A[3];
  for (int i = 0; i < 4; i++) {
    if (!(x[i] > 0) && dx[i] < 0) {
      dx[i] = 0;  // an empty tank stays empty until water flows in
    }
  }
}

static void fourtank_compute(const mjModel* m, mjData* d, int instance, int capability_bit) {
  const FourTank* t = fourtank_for(m, d, instance);
  if (!t) {
    return;  // act_dot is NaN
  }
  mjtNum u[2];
  reglab_read_controls(m, d, t->pump, 2, u);
  for (int j = 0; j < 2; j++) {
    d->actuator_force[t->pump[j]] = t->k[j] * u[j];
  }
}

static void fourtank_advance(const mjModel* m, mjData* d, int instance) {
  const FourTank* t = fourtank_for(m, d, instance);
  if (!t) {
    return;
  }
  mjtNum* x = d->act + t->actadr;
  for (int i = 0; i < 4; i++) {
    if (!(x[i] > 0)) {
      x[i] = 0;  // also catches NaN
    }
  }
}

void reglab_register_fourtank(void) {
  mjpPlugin plugin;
  mjp_defaultPlugin(&plugin);
  plugin.name = PLUGIN_NAME;
  plugin.capabilityflags |= mjPLUGIN_ACTUATOR;
  plugin.nattribute = sizeof(kAttributes) / sizeof(kAttributes[0]);
  plugin.attributes = kAttributes;
  plugin.nstate = fourtank_nstate;
  plugin.init = fourtank_init;
  plugin.destroy = fourtank_destroy;
  plugin.copy = fourtank_copy;
  plugin.reset = fourtank_reset;
  plugin.compute = fourtank_compute;
  plugin.advance = fourtank_advance;
  plugin.actuator_act_dot = fourtank_act_dot;
  mjp_registerPlugin(&plugin);
}
