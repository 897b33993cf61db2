#include "server/evolution/transplant.h"

#include <algorithm>

#include "absl/strings/str_cat.h"

namespace evo::evolution {
namespace {

using sim::LimbGroup;
using sim::MotorChannel;
using sim::MotorLayout;

constexpr int kMaxPeriod = 8;  // the series generator's (docs/model.md 1.3)

double Clamp01(double v) { return v < 0.0 ? 0.0 : (1.0 < v ? 1.0 : v); }

// A normalised value of `from` as the same angle in `to`'s range:
//   x = from.lo + v (from.hi - from.lo),  v' = clamp((x - to.lo) / (to.hi -
//   to.lo), 0, 1)
// and v itself when the ranges are the same (so a transplant within a
// species copies the motor program bit for bit).
double Remap(double v, const MotorChannel& from, const MotorChannel& to) {
  if (from.lo == to.lo && from.hi == to.hi) return v;
  const double x = from.lo + v * (from.hi - from.lo);
  return Clamp01((x - to.lo) / (to.hi - to.lo));
}

// The source channel for `want`: the same axis and attribute, and the same
// limb group, else every limb, else the legs (which carry a vertebrate),
// else the spine.
const MotorChannel* Match(const MotorLayout& source, const MotorChannel& want) {
  const LimbGroup order[] = {want.group, LimbGroup::kAll, LimbGroup::kLegs,
                             LimbGroup::kSpine};
  for (const LimbGroup group : order) {
    for (const MotorChannel& c : source.channels) {
      if (c.axis == want.axis && c.attribute == want.attribute &&
          c.group == group) {
        return &c;
      }
    }
  }
  return nullptr;
}

// A per-joint channel's values, normalised in its own range.
std::vector<double> JointValues(const MotorChannel& c,
                                absl::Span<const double> genes) {
  std::vector<double> values;
  for (int j = 0; j < c.joints; ++j) {
    values.push_back(genes[static_cast<size_t>(c.first_gene + j * c.stride)]);
  }
  return values;
}

// Moves channel `have` of `source` into channel `want` of `*out`.
void Transfer(const MotorChannel& have, absl::Span<const double> source,
              const MotorChannel& want, std::vector<double>* out) {
  const auto gene = [](absl::Span<const double> g, int i) {
    return g[static_cast<size_t>(i)];
  };
  std::vector<double>& o = *out;
  if (want.joints == 0 && have.joints == 0) {
    // Series onto series: the counter genes as they are, low and high moved
    // into the new range.
    for (int i = 0; i < 3; ++i) {
      o[static_cast<size_t>(want.first_gene + i)] =
          gene(source, have.first_gene + i);
    }
    for (int i = 3; i < 5; ++i) {
      o[static_cast<size_t>(want.first_gene + i)] =
          Remap(gene(source, have.first_gene + i), have, want);
    }
    return;
  }
  std::vector<double> values =
      have.joints == 0
          ? sim::GenerateSeries(&source[static_cast<size_t>(have.first_gene)],
                                want.joints)
          : JointValues(have, source);
  for (double& v : values) v = Remap(v, have, want);
  if (want.joints == 0) {
    // Per-joint values onto a series: the closest series.
    const sim::SeriesGenes fit = FitSeries(values);
    const double genes[5] = {fit.size, fit.start, fit.step, fit.low, fit.high};
    for (int i = 0; i < 5; ++i)
      o[static_cast<size_t>(want.first_gene + i)] = genes[i];
    return;
  }
  // Onto per-joint genes: joint j takes value j (a joint without one keeps
  // its own).
  for (int j = 0; j < want.joints && j < static_cast<int>(values.size()); ++j) {
    o[static_cast<size_t>(want.first_gene + j * want.stride)] =
        values[static_cast<size_t>(j)];
  }
}

}  // namespace

sim::SeriesGenes FitSeries(absl::Span<const double> values) {
  sim::SeriesGenes best;
  double best_error = -1.0;
  const size_t n = values.size();
  for (int period = 1; period <= kMaxPeriod; ++period) {
    for (int start = 0; start < period; ++start) {
      for (int step = 0; step < period; ++step) {
        // The counter's fractions f_j = ((start + j step) mod P) / P, j = 1..n,
        // and v_j ~ low (1 - f_j) + high f_j by least squares.
        std::vector<double> f(n);
        double saa = 0, sab = 0, sbb = 0, sav = 0, sbv = 0, mean = 0;
        for (size_t j = 0; j < n; ++j) {
          f[j] = static_cast<double>((start + static_cast<int>(j + 1) * step) %
                                     period) /
                 period;
          const double a = 1.0 - f[j], b = f[j], v = values[j];
          saa += a * a;
          sab += a * b;
          sbb += b * b;
          sav += a * v;
          sbv += b * v;
          mean += v;
        }
        mean /= static_cast<double>(n);
        double low = mean, high = mean;
        const double det = saa * sbb - sab * sab;
        if (det > 1e-12 * (saa * sbb + 1e-300)) {
          low = (sav * sbb - sbv * sab) / det;
          high = (saa * sbv - sab * sav) / det;
        }
        low = Clamp01(low);
        high = Clamp01(high);
        double error = 0;
        for (size_t j = 0; j < n; ++j) {
          const double d = low + f[j] * (high - low) - values[j];
          error += d * d;
        }
        if (best_error >= 0 && !(error < best_error - 1e-15)) continue;
        best_error = error;
        // Genes that decode to exactly this period, start and step.
        best.size = (period - 0.5) / kMaxPeriod;
        best.start = (start + 0.5) / period;
        best.step = (step + 0.5) / period;
        best.low = low;
        best.high = high;
      }
    }
  }
  return best;
}

absl::StatusOr<std::vector<double>> TransplantMotor(
    const sim::Species& body_species, absl::Span<const double> body_genes,
    const sim::Species& motor_species, absl::Span<const double> motor_genes) {
  if (absl::Status valid = sim::ValidateGenes(body_species, body_genes);
      !valid.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("body: ", valid.message()));
  }
  if (absl::Status valid = sim::ValidateGenes(motor_species, motor_genes);
      !valid.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("motor: ", valid.message()));
  }
  std::vector<double> out(body_genes.begin(), body_genes.end());
  const MotorLayout& from = *motor_species.motor;
  const MotorLayout& to = *body_species.motor;
  for (const MotorChannel& want : to.channels) {
    if (const MotorChannel* have = Match(from, want); have != nullptr) {
      Transfer(*have, motor_genes, want, &out);
    }
  }
  out[static_cast<size_t>(to.rate_gene)] =
      motor_genes[static_cast<size_t>(from.rate_gene)];
  if (to.phase_offset_gene >= 0 && from.phase_offset_gene >= 0) {
    out[static_cast<size_t>(to.phase_offset_gene)] =
        motor_genes[static_cast<size_t>(from.phase_offset_gene)];
  }
  return out;
}

}  // namespace evo::evolution
