// evo's walker2d physics against Box2D 2.4 simulating the same five-limb chain
// with the same motor program: evaluations per second on one core, and the
// ratio, all measured in the same run (issue 5, "benchmarks against peers").
// Everything runs on one thread, and rates are evaluations per second of that
// thread's CPU time (at least --min-seconds of it per figure), so a busy shared
// machine slows the wall clock but not the figures; wall time is printed too.
//
// What is the same on both sides:
//   - the genomes: kGenomeCount random walker2d genomes from a fixed seed,
//     expressed by sim::Express, so both sides drive the same phenotype;
//   - the figure: five 0.2 m limbs of 0.2 kg each (1 kg/m) in a chain, starting
//     in the pose of t = 0 with limb 0 along +x and its lowest point on the
//     ground;
//   - the controls: joint j follows rest + on * A sin(2 pi f t + phi), the same
//     targets at the same times t_k = k dt;
//   - dt = 1/120 s, 1200 steps (10 s), gravity 9.81 m/s^2, friction 0.9,
//     restitution 0.2 above 0.5 m/s, linear damping 0.1 /s and angular
//     damping 0.5 /s;
//   - one fresh world (Box2D) or Model (evo) per evaluation, built from the
//     genes inside the timed loop, and one thread.
// What differs (the point is the cost of simulating the same figure and
// controls, not identical motion):
//   - evo's figure is one rigid body whose shape is prescribed exactly by the
//     joint angles (docs/model.md 4); the ground is the only agent, with 4 impulse
//     iterations and contact impulses capped at 3 body weights.
//   - Box2D's figure is articulated: five dynamic boxes (0.2 m x 2 cm, density
//     so that each weighs 0.2 kg) joined by revolute joints whose motors track
//     the targets with a P-controller, motorSpeed = kGain (target - angle),
//     capped at maxMotorTorque = 3 M g x 0.2 m (evo's muscle strength, 3 body
//     weights, acting at one limb's length); 8 velocity and 3 position
//     iterations, single precision. The limbs do not collide with each other
//     (evo has no self-collision either), only with a static ground edge.
//     Damping acts per body rather than on the whole figure's momentum.
//
// Also printed, so that neither world is degenerate: the mean |displacement|
// of the centre of mass on each side, and Box2D's RMS joint tracking error.
//
//   build/tests/bench/box2d_bench [--quick] [--genomes N] [--min-seconds S]
//   (or scripts/bench). --quick: 4 genomes, 0.2 s of CPU per figure (the ctest
//   smoke).
#include <box2d/box2d.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/status/statusor.h"
#include "absl/strings/numbers.h"
#include "absl/types/span.h"
#include "tests/bench/bench_flags.h"
#include "server/sim/body.h"
#include "server/sim/evaluate.h"
#include "server/sim/model.h"
#include "server/sim/settings.h"
#include "server/sim/species.h"

ABSL_FLAG(bool, quick, false,
          "4 genomes for 0.2 s of CPU each (the ctest smoke run)");
ABSL_FLAG(int, genomes, 64, "genomes per figure");
ABSL_FLAG(double, min_seconds, 2.0, "CPU seconds per figure, at least");

namespace evo {
namespace {

using Clock = std::chrono::steady_clock;

constexpr uint64_t kSeed = 0x626f78326462656eULL;  // "box2dben"
constexpr int kBatchSize = 16;                     // as the engine's workers
constexpr float kLimbThickness = 0.02f;            // m
constexpr float kGain = 30.0f;                     // 1/s, motor P-controller
constexpr int kVelocityIterations = 8;
constexpr int kPositionIterations = 3;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

[[noreturn]] void Fail(const std::string& what) {
  std::printf("box2d_bench: FAILED: %s\n", what.c_str());
  std::exit(1);
}

// SplitMix64 (Steele, Lea, Flood 2014).
uint64_t SplitMix64(uint64_t* state) {
  uint64_t z = (*state += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

std::vector<std::vector<double>> RandomWalkerGenomes(int count) {
  uint64_t state = kSeed;
  std::vector<std::vector<double>> genomes(static_cast<size_t>(count));
  for (std::vector<double>& genes : genomes) {
    genes.resize(static_cast<size_t>(sim::Walker2dSpecies().gene_count));
    for (double& g : genes) {
      g = static_cast<double>(SplitMix64(&state) >> 11) * 0x1p-53;
    }
  }
  return genomes;
}

sim::Phenotype ExpressOrDie(const std::vector<double>& genes) {
  absl::StatusOr<sim::Phenotype> p = sim::Express("walker2d", genes);
  if (!p.ok()) Fail(std::string(p.status().message()));
  return *std::move(p);
}

// docs/model.md 2: the target angle of a motor at time t.
double TargetAngle(const sim::MotorProgram& program, const sim::Motor& m,
                   double t) {
  if (!m.on) return m.rest;
  return m.rest +
         m.amplitude * std::sin(2 * M_PI * program.rate_hz * t + m.phase);
}

struct Box2dOutcome {
  double displacement = 0;     // centre of mass x, end minus start, m
  double tracking_sq_sum = 0;  // sum over steps and joints of error^2, rad^2
  int64_t tracking_samples = 0;
};

// Mass-weighted centre of mass x of the limbs.
double CentreOfMassX(const std::vector<b2Body*>& limbs) {
  double mx = 0, m = 0;
  for (const b2Body* b : limbs) {
    mx += static_cast<double>(b->GetMass() * b->GetWorldCenter().x);
    m += static_cast<double>(b->GetMass());
  }
  return mx / m;
}

// The limbs' pose at t = 0: absolute angle of each limb and position of each
// node, limb 0 along +x from node 0, lifted so the lowest box corner rests on
// the ground's skin.
struct Pose {
  std::vector<double> angle;   // per limb, rad
  std::vector<b2Vec2> centre;  // per limb, m
};

Pose InitialPose(const sim::Phenotype& p) {
  const int limbs = p.body.limb_count();
  Pose pose;
  std::vector<double> node_x{0}, node_y{0};
  double beta = 0;
  for (int k = 0; k < limbs; ++k) {
    if (k > 0) {
      beta += TargetAngle(p.motor, p.motor.pitch[static_cast<size_t>(k)], 0);
    }
    const double length = p.body.length[static_cast<size_t>(k)];
    pose.angle.push_back(beta);
    node_x.push_back(node_x.back() + length * std::cos(beta));
    node_y.push_back(node_y.back() + length * std::sin(beta));
  }
  double lowest = 1e9;
  for (int k = 0; k < limbs; ++k) {
    const double half_t = kLimbThickness / 2, a = pose.angle[size_t(k)];
    for (int end : {k, k + 1}) {
      lowest = std::min(lowest, node_y[size_t(end)] - half_t * std::cos(a));
      lowest = std::min(lowest, node_y[size_t(end)] + half_t * std::cos(a));
    }
  }
  const double lift = b2_polygonRadius - lowest;
  for (int k = 0; k < limbs; ++k) {
    pose.centre.push_back(b2Vec2(
        static_cast<float>((node_x[size_t(k)] + node_x[size_t(k + 1)]) / 2),
        static_cast<float>((node_y[size_t(k)] + node_y[size_t(k + 1)]) / 2 +
                           lift)));
  }
  return pose;
}

void AddGround(b2World* world) {
  b2BodyDef def;
  b2Body* ground = world->CreateBody(&def);
  b2EdgeShape edge;
  edge.SetTwoSided(b2Vec2(-1000.0f, 0.0f), b2Vec2(1000.0f, 0.0f));
  b2FixtureDef fixture;
  fixture.shape = &edge;
  fixture.friction = 0.9f;
  ground->CreateFixture(&fixture);
}

std::vector<b2Body*> AddLimbs(const sim::Phenotype& p, const Pose& pose,
                              b2World* world) {
  std::vector<b2Body*> bodies;
  for (int k = 0; k < p.body.limb_count(); ++k) {
    const float length = static_cast<float>(p.body.length[size_t(k)]);
    const float mass = static_cast<float>(p.body.mass[size_t(k)]);
    b2BodyDef def;
    def.type = b2_dynamicBody;
    def.position = pose.centre[size_t(k)];
    def.angle = static_cast<float>(pose.angle[size_t(k)]);
    def.linearDamping = 0.1f;
    def.angularDamping = 0.5f;
    b2Body* body = world->CreateBody(&def);
    b2PolygonShape box;
    box.SetAsBox(length / 2, kLimbThickness / 2);
    b2FixtureDef fixture;
    fixture.shape = &box;
    fixture.density = mass / (length * kLimbThickness);
    fixture.friction = 0.9f;
    fixture.restitution = 0.2f;
    fixture.restitutionThreshold = 0.5f;
    fixture.filter.groupIndex = -1;  // limbs never collide with each other
    body->CreateFixture(&fixture);
    bodies.push_back(body);
  }
  return bodies;
}

// Joint k (k >= 1) between limb k - 1 and limb k, at node k; its angle is the
// limbs' relative angle, as evo's joint angle is.
std::vector<b2RevoluteJoint*> AddJoints(const sim::Phenotype& p,
                                        const std::vector<b2Body*>& limbs,
                                        b2World* world) {
  double total_mass = 0;
  for (double m : p.body.mass) total_mass += m;
  // evo's muscle strength (3 body weights) acting at one limb's length.
  const float max_torque = static_cast<float>(3.0 * total_mass * 9.81 * 0.2);
  std::vector<b2RevoluteJoint*> joints(1, nullptr);
  for (size_t k = 1; k < limbs.size(); ++k) {
    const float half = static_cast<float>(p.body.length[k - 1]) / 2;
    b2RevoluteJointDef def;
    def.Initialize(limbs[k - 1], limbs[k],
                   limbs[k - 1]->GetWorldPoint(b2Vec2(half, 0)));
    def.referenceAngle = 0;
    def.enableMotor = true;
    def.maxMotorTorque = max_torque;
    joints.push_back(static_cast<b2RevoluteJoint*>(world->CreateJoint(&def)));
  }
  return joints;
}

// One evaluation in a fresh Box2D world: 1200 steps of 1/120 s, each setting
// every motor's speed from its tracking error at the step's end time.
Box2dOutcome EvaluateBox2d(const std::vector<double>& genes,
                           const sim::Settings& settings) {
  const sim::Phenotype p = ExpressOrDie(genes);
  b2World world(b2Vec2(0.0f, static_cast<float>(-settings.gravity)));
  AddGround(&world);
  const std::vector<b2Body*> limbs = AddLimbs(p, InitialPose(p), &world);
  const std::vector<b2RevoluteJoint*> joints = AddJoints(p, limbs, &world);
  const double start_x = CentreOfMassX(limbs);
  const float dt = static_cast<float>(settings.dt());
  Box2dOutcome out;
  for (int64_t k = 0; k < settings.step_count(); ++k) {
    const double t = static_cast<double>(k + 1) * settings.dt();
    for (size_t j = 1; j < joints.size(); ++j) {
      const double error = TargetAngle(p.motor, p.motor.pitch[j], t) -
                           joints[j]->GetJointAngle();
      joints[j]->SetMotorSpeed(kGain * static_cast<float>(error));
      out.tracking_sq_sum += error * error;
      ++out.tracking_samples;
    }
    world.Step(dt, kVelocityIterations, kPositionIterations);
  }
  out.displacement = CentreOfMassX(limbs) - start_x;
  if (!std::isfinite(out.displacement)) Fail("Box2D: non-finite state");
  return out;
}

// This thread's CPU time, s. Rates are per CPU second, so "on one core" holds
// even on a shared machine, where wall time includes time spent descheduled.
double ThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) +
         1e-9 * static_cast<double>(ts.tv_nsec);
}

struct Rate {
  double per_second = 0;  // evaluations per CPU second
  double mean_abs_displacement = 0;
  int64_t evaluations = 0;
  double cpu_seconds = 0, wall_seconds = 0;
};

// Repeats `pass` (which evaluates all genomes once and returns the sum of
// |displacement|) until at least min_seconds of CPU time have passed.
template <typename Pass>
Rate Measure(int genomes, double min_seconds, Pass pass) {
  Rate r;
  double abs_sum = 0;
  const Clock::time_point start = Clock::now();
  const double cpu_start = ThreadCpuSeconds();
  do {
    abs_sum += pass();
    r.evaluations += genomes;
  } while (ThreadCpuSeconds() - cpu_start < min_seconds);
  r.cpu_seconds = ThreadCpuSeconds() - cpu_start;
  r.wall_seconds = Seconds(start);
  r.per_second = static_cast<double>(r.evaluations) / r.cpu_seconds;
  r.mean_abs_displacement = abs_sum / static_cast<double>(r.evaluations);
  return r;
}

// evo through EvaluateBatch, kBatchSize genomes per call (express and compile
// included, as Box2D's world building is).
double EvoBatchedPass(const std::vector<std::vector<double>>& genomes,
                      const sim::Settings& settings) {
  double abs_sum = 0;
  std::vector<sim::Model> models(kBatchSize);
  for (size_t first = 0; first < genomes.size(); first += kBatchSize) {
    std::vector<const sim::Model*> batch;
    for (size_t i = first; i < std::min(genomes.size(), first + kBatchSize);
         ++i) {
      absl::StatusOr<sim::Model> m =
          sim::Compile(ExpressOrDie(genomes[i]), settings);
      if (!m.ok()) Fail(std::string(m.status().message()));
      models[i - first] = *std::move(m);
      batch.push_back(&models[i - first]);
    }
    for (const absl::StatusOr<sim::Evaluation>& e : sim::EvaluateBatch(batch)) {
      if (!e.ok()) Fail(std::string(e.status().message()));
      abs_sum += std::fabs(e->displacement);
    }
  }
  return abs_sum;
}

// evo one genome at a time through Evaluate(species, genes, settings).
double EvoSinglePass(const std::vector<std::vector<double>>& genomes,
                     const sim::Settings& settings) {
  double abs_sum = 0;
  for (const std::vector<double>& genes : genomes) {
    absl::StatusOr<sim::Evaluation> e =
        sim::Evaluate("walker2d", genes, settings);
    if (!e.ok()) Fail(std::string(e.status().message()));
    abs_sum += std::fabs(e->displacement);
  }
  return abs_sum;
}

void PrintRow(const char* name, const Rate& r, const Rate& box2d) {
  std::printf("%-28s %12.0f %8.2f %8.2f %8.1fx %14.3f\n", name, r.per_second,
              r.cpu_seconds, r.wall_seconds, r.per_second / box2d.per_second,
              r.mean_abs_displacement);
}

struct Flags {
  int genome_count = 64;
  double min_seconds = 2.0;  // of CPU time per figure
};

Flags ParseFlags(int argc, char** argv) {
  static const base::CommandLine line{
      .synopsis = "box2d_bench [--quick] [--genomes N] [--min-seconds S]\n",
      .flags = {base::Flag(FLAGS_quick), base::Flag(FLAGS_genomes, "N"),
                base::Flag(FLAGS_min_seconds, "S")},
      .max_positional = 0,
      .epilogue = "",
  };
  const base::ParsedCommandLine parsed =
      bench::ParseBenchFlags(line, argc, argv, "box2d_bench");
  Flags flags;
  flags.genome_count = absl::GetFlag(FLAGS_genomes);
  flags.min_seconds = absl::GetFlag(FLAGS_min_seconds);
  if (absl::GetFlag(FLAGS_quick)) {
    if (!parsed.Given("genomes")) flags.genome_count = 4;
    if (!parsed.Given("min_seconds")) flags.min_seconds = 0.2;
  }
  bench::RequireRange("box2d_bench", "genomes", flags.genome_count, 1, 100000);
  if (!(flags.min_seconds > 0)) Fail("--min-seconds must be above 0");
  return flags;
}

int Main(int argc, char** argv) {
  const Flags flags = ParseFlags(argc, argv);
  const int genome_count = flags.genome_count;
  const double min_seconds = flags.min_seconds;
  const std::vector<std::vector<double>> genomes =
      RandomWalkerGenomes(genome_count);
  const sim::Settings settings;  // docs/model.md defaults: 1/120 s, 10 s
  std::printf(
      "walker2d, %d random genomes, %lld steps of 1/%d s per evaluation, one "
      "thread; Box2D (b2_version %d.%d.%d), %d velocity / %d position "
      "iterations\n\n",
      genome_count, static_cast<long long>(settings.step_count()),
      settings.steps_per_second, b2_version.major, b2_version.minor,
      b2_version.revision, kVelocityIterations, kPositionIterations);

  double tracking_sq = 0;
  int64_t tracking_n = 0;
  const Rate box2d = Measure(genome_count, min_seconds, [&] {
    double abs_sum = 0;
    for (const std::vector<double>& genes : genomes) {
      const Box2dOutcome o = EvaluateBox2d(genes, settings);
      abs_sum += std::fabs(o.displacement);
      tracking_sq += o.tracking_sq_sum;
      tracking_n += o.tracking_samples;
    }
    return abs_sum;
  });
  const Rate batched = Measure(genome_count, min_seconds, [&] {
    return EvoBatchedPass(genomes, settings);
  });
  const Rate single = Measure(genome_count, min_seconds,
                              [&] { return EvoSinglePass(genomes, settings); });

  std::printf("%-28s %12s %8s %8s %9s %14s\n", "", "evals/s", "cpu s", "wall s",
              "vs Box2D", "mean |disp| m");
  PrintRow("evo EvaluateBatch", batched, box2d);
  PrintRow("evo Evaluate (one by one)", single, box2d);
  PrintRow("Box2D 2.4 (world per eval)", box2d, box2d);
  const double rms_deg =
      std::sqrt(tracking_sq / static_cast<double>(tracking_n)) * 180 / M_PI;
  std::printf("\nBox2D joint tracking error, RMS over all steps: %.2f deg\n",
              rms_deg);
  std::printf("ratio evo EvaluateBatch / Box2D: %.1fx (target >= 60x, issue 13)\n",
              batched.per_second / box2d.per_second);
  std::printf("ratio evo Evaluate / Box2D: %.1fx\n",
              single.per_second / box2d.per_second);
  // A world where nothing moves would be cheap and meaningless.
  if (box2d.mean_abs_displacement < 1e-3) Fail("the Box2D walkers do not move");
  if (batched.mean_abs_displacement < 1e-3) Fail("the evo walkers do not move");
  return 0;
}

}  // namespace
}  // namespace evo

int main(int argc, char** argv) { return evo::Main(argc, argv); }
