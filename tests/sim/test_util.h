// Helpers shared by the simulation tests: reproducible random genomes and
// runners that expose every step.
#ifndef EVO_TESTS_SIM_TEST_UTIL_H_
#define EVO_TESTS_SIM_TEST_UTIL_H_

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "gtest/gtest.h"
#include "server/sim/model.h"
#include "server/sim/species.h"

namespace evo::sim::testing {

// SplitMix64 (Steele, Lea, Flood 2014): a tiny reproducible generator for test
// data.
class SplitMix64 {
 public:
  explicit SplitMix64(uint64_t seed) : state_(seed) {}
  uint64_t Next() {
    uint64_t z = (state_ += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  // Uniform in [0, 1) with 53 random bits.
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }

 private:
  uint64_t state_;
};

inline std::vector<double> RandomGenes(const Species& species,
                                       SplitMix64* rng) {
  std::vector<double> genes(static_cast<size_t>(species.gene_count));
  for (double& g : genes) g = rng->Uniform();
  return genes;
}

// Sets the five genes of the series starting at `first` so that every value is
// v.
inline void SetConstantSeries(std::vector<double>* genes, int first, double v) {
  (*genes)[static_cast<size_t>(first)] = 0.0;      // period 1
  (*genes)[static_cast<size_t>(first + 1)] = 0.0;  // start
  (*genes)[static_cast<size_t>(first + 2)] = 0.0;  // step
  (*genes)[static_cast<size_t>(first + 3)] = v;    // low
  (*genes)[static_cast<size_t>(first + 4)] = v;    // high
}

inline Model CompileOrDie(const Species& species,
                          const std::vector<double>& genes,
                          const Settings& settings = {}) {
  absl::StatusOr<Phenotype> p = Express(species.name, genes);
  EXPECT_TRUE(p.ok()) << p.status();
  absl::StatusOr<Model> m = Compile(*p, settings);
  EXPECT_TRUE(m.ok()) << m.status();
  return *m;
}

inline Model CompileOrDie(const Phenotype& phenotype,
                          const Settings& settings = {}) {
  absl::StatusOr<Model> m = Compile(phenotype, settings);
  EXPECT_TRUE(m.ok()) << m.status();
  return *m;
}

}  // namespace evo::sim::testing

#endif  // EVO_TESTS_SIM_TEST_UTIL_H_
