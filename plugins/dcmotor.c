// reglab.dcmotor: the armature circuit of a DC motor (Hagernäs 2009, Lab 1).
//
//   L di/dt = V - R i - K w,        torque = K i
//
// V is the terminal voltage (the actuator's control, clamped to its ctrlrange:
// the supply range; 0 while any control is NaN, as for MuJoCo's native
// actuators: reglab_read_controls), i the armature current (the actuator's one
// act entry, A), w the actuator velocity (rad/s through a joint transmission),
// R the resistance (ohm), L the inductance (H), K the motor constant
// (N m/A = V s/rad).
// actuator_force is K i; the transmission's gear maps it to the joint.

#include <math.h>
#include "reglab_plugins.h"

#define PLUGIN_NAME "reglab.dcmotor"

typedef struct {
  ReglabBlock head;  // head.bad: the model's config was refused, act_dot and force are NaN
  mjtNum R, L, K;
  int actuator;
  int actadr;
} DcMotor;

static const char* kAttributes[] = {"resistance", "inductance", "motorconst"};

static int dcmotor_nstate(const mjModel* m, int instance) { return 0; }

static int dcmotor_configure(const mjModel* m, int instance, void* block) {
  DcMotor* motor = (DcMotor*)block;
  if (reglab_config_number(m, instance, PLUGIN_NAME, "resistance", 0, INFINITY, 1, &motor->R) ||
      reglab_config_number(m, instance, PLUGIN_NAME, "inductance", 0, INFINITY, 1, &motor->L) ||
      reglab_config_number(m, instance, PLUGIN_NAME, "motorconst", 0, INFINITY, 0, &motor->K)) {
    return -1;
  }
  int ids[1];
  int count = reglab_instance_actuators(m, instance, ids, 1);
  if (count != 1) {
    mju_warning(PLUGIN_NAME ": one instance drives exactly one actuator; found %d", count);
    return -1;
  }
  if (m->actuator_dyntype[ids[0]] != mjDYN_NONE) {
    mju_warning(PLUGIN_NAME ": the actuator must have dyntype 'none' (the plugin owns its act entry)");
    return -1;
  }
  if (m->actuator_actnum[ids[0]] != 1) {
    mju_warning(PLUGIN_NAME ": actdim must be 1 (the armature current); got %d", m->actuator_actnum[ids[0]]);
    return -1;
  }
  motor->actuator = ids[0];
  motor->actadr = m->actuator_actadr[ids[0]];
  return 0;
}

static int dcmotor_init(const mjModel* m, mjData* d, int instance) {
  return reglab_init_block(m, d, instance, sizeof(DcMotor), dcmotor_configure, PLUGIN_NAME);
}

static const DcMotor* dcmotor_for(const mjModel* m, mjData* d, int instance) {
  return (const DcMotor*)reglab_block_for(m, d, instance, dcmotor_configure, PLUGIN_NAME);
}

static void dcmotor_destroy(mjData* d, int instance) { reglab_free_plugin_data(d, instance); }

static void dcmotor_copy(mjData* dest, const mjModel* m, const mjData* src, int instance) {
  reglab_copy_plugin_data(dest, src, instance, sizeof(DcMotor), PLUGIN_NAME);
}

static void dcmotor_reset(const mjModel* m, mjtNum* plugin_state, void* plugin_data, int instance) {}

static void dcmotor_act_dot(const mjModel* m, mjData* d, int instance) {
  const DcMotor* motor = dcmotor_for(m, d, instance);
  if (!motor) {
    d->act_dot[((const DcMotor*)d->plugin_data[instance])->actadr] = NAN;  // MuJoCo's instability check stops
    return;
  }
  mjtNum V;
  reglab_read_controls(m, d, &motor->actuator, 1, &V);
  mjtNum i = d->act[motor->actadr];
  mjtNum w = d->actuator_velocity[motor->actuator];
  d->act_dot[motor->actadr] = (V - motor->R * i - motor->K * w) / motor->L;
}

static void dcmotor_compute(const mjModel* m, mjData* d, int instance, int capability_bit) {
  const DcMotor* motor = dcmotor_for(m, d, instance);
  if (!motor) {
    return;  // act_dot is NaN
  }
  d->actuator_force[motor->actuator] = motor->K * d->act[motor->actadr];
}

void reglab_register_dcmotor(void) {
  mjpPlugin plugin;
  mjp_defaultPlugin(&plugin);
  plugin.name = PLUGIN_NAME;
  plugin.capabilityflags |= mjPLUGIN_ACTUATOR;
  plugin.nattribute = sizeof(kAttributes) / sizeof(kAttributes[0]);
  plugin.attributes = kAttributes;
  plugin.nstate = dcmotor_nstate;
  plugin.init = dcmotor_init;
  plugin.destroy = dcmotor_destroy;
  plugin.copy = dcmotor_copy;
  plugin.reset = dcmotor_reset;
  plugin.compute = dcmotor_compute;
  plugin.actuator_act_dot = dcmotor_act_dot;
  mjp_registerPlugin(&plugin);
}
