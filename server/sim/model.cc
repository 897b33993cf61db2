#include "server/sim/model.h"

#include <limits>

namespace evo::sim {
namespace {

CompiledMotor CompileMotor(const Motor& m) {
  CompiledMotor c;
  c.rest = m.rest;
  c.amplitude = m.amplitude;
  c.phase = m.phase;
  c.on = m.on;
  const SinCosResult rest = SinCos(m.rest);
  c.rest_cos = rest.cos;
  c.rest_sin = rest.sin;
  const SinCosResult phase = SinCos(m.phase);
  c.phase_cos = phase.cos;
  c.phase_sin = phase.sin;
  return c;
}

}  // namespace

absl::StatusOr<Model> Compile(const Phenotype& phenotype,
                              const Settings& settings) {
  absl::Status status = ValidatePhenotype(phenotype);
  if (!status.ok()) return status;
  status = ValidateSettings(settings);
  if (!status.ok()) return status;

  const Body& body = phenotype.body;
  Model m;
  m.dims = body.dims;
  m.limb_count = body.limb_count();
  m.node_count = body.node_count();
  for (int k = 0; k < m.limb_count; ++k) {
    const size_t i = static_cast<size_t>(k);
    const int start = body.parent[i];
    m.start_node[i] = start;
    m.ref_limb[i] = start <= 1 ? 0 : start - 1;
    m.reversed[i] = k > 0 && start == 0;
    m.length[i] = body.length[i];
    m.mass[i] = body.mass[i];
    m.rod_inertia[i] = body.mass[i] * body.length[i] * body.length[i] / 12.0;
    m.pitch[i] = CompileMotor(phenotype.motor.pitch[i]);
    if (m.dims == 3) m.yaw[i] = CompileMotor(phenotype.motor.yaw[i]);
    m.total_mass += body.mass[i];
  }
  m.inv_mass = 1.0 / m.total_mass;
  m.omega = kTwoPi * phenotype.motor.rate_hz;

  m.settings = settings;
  m.dt = settings.dt();
  m.inv_dt = static_cast<double>(settings.steps_per_second);
  m.step_count = settings.step_count();
  m.linear_keep = 1.0 - settings.linear_damping * m.dt;
  m.angular_keep = 1.0 - settings.angular_damping * m.dt;
  // Evaluated as (S M) g dt, left to right: version 1's hashes depend on it.
  m.max_normal_impulse =
      settings.muscle_strength * m.total_mass * settings.gravity * m.dt;
  m.motor_tick = m.dt / kMotorTicksPerStep;
  if (settings.physics_version == 2) {
    m.max_normal_impulse = std::numeric_limits<double>::infinity();
    m.max_push_impulse =
        settings.muscle_strength * m.total_mass * settings.gravity * m.dt;
    // P M g (1 m/s) dt.
    m.max_muscle_work =
        settings.muscle_power * m.total_mass * settings.gravity * m.dt;
  }
  return m;
}

}  // namespace evo::sim
