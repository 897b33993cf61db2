// Clip behaviours through a real evod: Transplant puts one genome's motor
// program on another's body, across species and populations, records both
// as parents and is deterministic (the CLI's transplant: evod_clients_test).
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "server/evolution/transplant.h"
#include "server/sim/species.h"
#include "tests/service/test_fixture.h"

namespace evo::testing {
namespace {

using ::testing::HasSubstr;

class EvodTransplantTest : public EvodTest {
 protected:
  void SetUp() override {
    EvodTest::SetUp();
    StartServer(2);
  }
};

TEST_F(EvodTransplantTest, AWalkersGaitOnAVertebratesBody) {
  const v1::Population walkers =
      CreatePopulation(client_.get(), "walker2d", 6, 1);
  const v1::Population spines =
      CreatePopulation(client_.get(), "vertebrate2d", 6, 2);
  WaitIdle(client_.get(), walkers.name());
  WaitIdle(client_.get(), spines.name());
  const v1::Genome walker = AllGenomes(client_.get(), walkers.name()).at(3);
  const v1::Genome spine = AllGenomes(client_.get(), spines.name()).at(4);

  v1::TransplantRequest request;
  request.set_body(spine.name());
  request.set_motor(walker.name());
  ASSERT_OK_AND_ASSIGN(made, client_->Transplant(request));
  const v1::Genome& child = made.child();
  EXPECT_EQ(child.population(), spines.name());
  EXPECT_EQ(child.species(), "vertebrate2d");
  EXPECT_EQ(child.origin(), v1::TRANSPLANT);
  ASSERT_EQ(child.parents_size(), 2);
  EXPECT_EQ(child.parents(0), spine.name());
  EXPECT_EQ(child.parents(1), walker.name());
  // Exactly the operator's genes.
  const std::vector<double> body(spine.genes().begin(), spine.genes().end());
  const std::vector<double> motor(walker.genes().begin(), walker.genes().end());
  const std::vector<double> expected = *evolution::TransplantMotor(
      sim::Vertebrate2dSpecies(), body, sim::Walker2dSpecies(), motor);
  EXPECT_EQ(std::vector<double>(child.genes().begin(), child.genes().end()),
            expected);
  // The same two make the same child.
  ASSERT_OK_AND_ASSIGN(again, client_->Transplant(request));
  EXPECT_EQ(again.child().genes().size(), child.genes().size());
  for (int i = 0; i < child.genes_size(); ++i) {
    EXPECT_EQ(again.child().genes(i), child.genes(i));
  }
  // The lineage shows both sources, across the two populations.
  v1::GetLineageRequest lineage;
  lineage.set_genome(child.name());
  lineage.set_depth(1);
  ASSERT_OK_AND_ASSIGN(ancestors, client_->GetLineage(lineage));
  ASSERT_EQ(ancestors.ancestors_size(), 2);
  std::vector<std::string> names = {ancestors.ancestors(0).name(),
                                    ancestors.ancestors(1).name()};
  EXPECT_THAT(names,
              ::testing::UnorderedElementsAre(spine.name(), walker.name()));
  // It is evaluated like any genome.
  WaitIdle(client_.get(), spines.name());
  v1::GetGenomeRequest get;
  get.set_name(child.name());
  ASSERT_OK_AND_ASSIGN(evaluated, client_->GetGenome(get));
  EXPECT_EQ(evaluated.state(), v1::DONE);
}

TEST_F(EvodTransplantTest, BadNamesAreNamedAndChangeNothing) {
  const v1::Population morphs =
      CreatePopulation(client_.get(), "morph3d", 4, 3);
  const std::vector<v1::Genome> before = AllGenomes(client_.get(), morphs.name());
  v1::TransplantRequest request;
  request.set_body("genomes/x");
  request.set_motor(before[1].name());
  absl::Status bad = client_->Transplant(request).status();
  EXPECT_EQ(bad.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(bad.message(), HasSubstr("body"));
  request.set_body(before[0].name());
  request.set_motor("");
  bad = client_->Transplant(request).status();
  EXPECT_EQ(bad.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(bad.message(), HasSubstr("motor"));
  request.set_motor("genomes/424242");
  bad = client_->Transplant(request).status();
  EXPECT_EQ(bad.code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(AllGenomes(client_.get(), morphs.name()).size(), before.size());
}

}  // namespace
}  // namespace evo::testing
