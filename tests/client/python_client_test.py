#!/usr/bin/python3
"""client/python against a fake Evo service written with grpcio.

    /usr/bin/python3 tests/client/python_client_test.py STUBS_DIR

STUBS_DIR holds evo/v1/evo_pb2.py (build/proto/python). Runs example.py as a
process against the fake and checks its output and exit codes.
"""

import os
import subprocess
import sys
import unittest
from concurrent import futures

HERE = os.path.dirname(os.path.abspath(__file__))
PYTHON_DIR = os.path.join(os.path.dirname(os.path.dirname(HERE)), "client", "python")
STUBS = sys.argv.pop(1) if len(sys.argv) > 1 else None
sys.path.insert(0, PYTHON_DIR)

import grpc  # noqa: E402

import evo_client  # noqa: E402

evo_client.load_stubs(STUBS)
pb, pb_grpc = evo_client.pb, evo_client.pb_grpc


class FakeEvo(pb_grpc.EvoServicer):
    """Populations get id 7; Evolve streams a message per generation."""

    def ListSpecies(self, request, context):
        return pb.ListSpeciesResponse(species=[
            pb.SpeciesInfo(name="walker2d", gene_count=17, dims=2),
            pb.SpeciesInfo(name="vertebrate3d", gene_count=93, dims=3)])

    def CreatePopulation(self, request, context):
        if request.species != "walker2d":
            context.abort(grpc.StatusCode.INVALID_ARGUMENT, "species: unknown")
        population = pb.Population(name="populations/7", species=request.species,
                                   size=request.size, seed=request.seed,
                                   fitness=request.fitness,
                                   fitness_path=request.fitness_path)
        if request.HasField("map_elites"):
            population.map_elites.CopyFrom(request.map_elites)
        return population

    def GetGaitMap(self, request, context):
        return pb.GaitMap(population=request.population, x=request.x, y=request.y,
                          genomes=3, cells=[pb.GaitMapCell(x=1, y=2, count=3,
                                                           best_genome="genomes/5")])

    def Transplant(self, request, context):
        return pb.TransplantResponse(child=pb.Genome(
            name="genomes/99", origin=pb.TRANSPLANT,
            parents=[request.body, request.motor]))

    def Evolve(self, request, context):
        for g in range(1, request.generations + 1):
            yield pb.EvolutionProgress(
                population=request.population, generation=g,
                target_generation=request.generations, evaluated=20, members=20,
                best_fitness=g * 0.5, mean_fitness=0.1,
                state=pb.IDLE if g == request.generations else pb.EVOLVING)

    def ListGenerationStats(self, request, context):
        """Generations 0..4 of populations/7, two per page."""
        first = request.start_generation
        generations = [pb.GenerationStats(generation=g, members=20,
                                          median_fitness=g * 0.25)
                       for g in range(first, min(first + 2, 5))]
        more = first + 2 < 5
        return pb.ListGenerationStatsResponse(
            generations=generations, next_start_generation=first + 2 if more else 0)

    def ListGenomes(self, request, context):
        if request.order == pb.BY_FITNESS:
            assert request.page_size == 1
            return pb.ListGenomesResponse(genomes=[pb.Genome(
                name="genomes/42", fitness=2.5,
                genes=[0.1, 0.30000000000000004, 1.0])])
        return self.genome_page(int(request.page_token or "1"), 2)

    def StreamGenomes(self, request, context):
        """populations/7 in pages of three; populations/8 as an evod without it."""
        if request.population == "populations/8":
            context.abort(grpc.StatusCode.UNIMPLEMENTED, "Method not found!")
        first = 1
        while first:
            page = self.genome_page(first, 3)
            yield page
            first = int(page.next_page_token or "0")

    @staticmethod
    def genome_page(first, size):
        """genomes/1 .. genomes/7, `size` from `first` on."""
        last = min(first + size, 8)
        return pb.ListGenomesResponse(
            genomes=[pb.Genome(name="genomes/%d" % i) for i in range(first, last)],
            next_page_token=str(last) if last < 8 else "")


class PythonClientTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.server = grpc.server(futures.ThreadPoolExecutor(max_workers=4))
        pb_grpc.add_EvoServicer_to_server(FakeEvo(), cls.server)
        cls.port = cls.server.add_insecure_port("127.0.0.1:0")
        cls.server.start()
        cls.address = "127.0.0.1:%d" % cls.port

    @classmethod
    def tearDownClass(cls):
        cls.server.stop(None)

    def run_example(self, *args):
        command = [sys.executable, os.path.join(PYTHON_DIR, "example.py"), *args]
        if STUBS:
            command += ["--stubs", STUBS]
        return subprocess.run(command, capture_output=True, text=True, timeout=60)

    def test_example_prints_the_best_genome_last(self):
        result = self.run_example("--server", self.address, "--generations", "3")
        self.assertEqual(result.returncode, 0, result.stderr)
        lines = result.stdout.strip().split("\n")
        self.assertEqual(lines[0], "created populations/7: walker2d, size 20, seed 1")
        self.assertEqual(len(lines), 5)  # created, 3 progress lines, best
        self.assertEqual(
            lines[1], "populations/7 generation 1/3 evaluated 20/20 best 0.500000 "
            "mean 0.100000 state EVOLVING")
        self.assertEqual(
            lines[-1], "best genomes/42 fitness 2.500000 genes 0.1,0.30000000000000004,1.0")

    def test_example_reports_an_unreachable_server(self):
        result = self.run_example("--server", "127.0.0.1:1", "--timeout", "5")
        self.assertEqual(result.returncode, 1)
        self.assertTrue(result.stderr.startswith("example.py: UNAVAILABLE: "),
                        result.stderr)

    def test_client_helpers(self):
        with evo_client.connect(self.address, ready_timeout=10) as client:
            population = client.create_population("walker2d", size=20, seed=1)
            self.assertEqual(population.name, "populations/7")
            hop = evo_client.fitness_path([(0, 1), (1, 1.5), (2, 1)], times=[0, 5, 10])
            follower = client.create_population("walker2d", size=20, seed=1, fitness_path=hop)
            self.assertEqual(follower.fitness, pb.FOLLOW_PATH)
            self.assertEqual(list(follower.fitness_path.points), [0, 1, 1, 1.5, 2, 1])
            self.assertEqual(list(follower.fitness_path.times), [0, 5, 10])
            many = client.create_population("walker2d", size=20, seed=1, map_elites=True)
            self.assertTrue(many.HasField("map_elites"))
            self.assertFalse(follower.HasField("map_elites"))
            gait_map = client.gait_map("populations/7",
                                       y=pb.GaitMapAxis(measure=pb.MEASURE_MOTOR_CLOCK))
            self.assertEqual(gait_map.y.measure, pb.MEASURE_MOTOR_CLOCK)
            self.assertEqual(gait_map.cells[0].best_genome, "genomes/5")
            child = client.transplant("genomes/1", "genomes/2")
            self.assertEqual(child.origin, pb.TRANSPLANT)
            self.assertEqual(list(child.parents), ["genomes/1", "genomes/2"])
            with self.assertRaises(grpc.RpcError) as raised:
                client.create_population("nope", size=20, seed=1)
            self.assertEqual(evo_client.error_line(raised.exception),
                             "INVALID_ARGUMENT: species: unknown")
            progress = list(client.evolve("populations/7", 2))
            self.assertEqual([p.generation for p in progress], [1, 2])
            self.assertEqual(client.best_genome("populations/7").name, "genomes/42")
            stats = list(client.generation_stats("populations/7"))
            self.assertEqual([s.generation for s in stats], [0, 1, 2, 3, 4])
            self.assertEqual(stats[3].median_fitness, 0.75)
            tail = list(client.generation_stats("populations/7", start_generation=3))
            self.assertEqual([s.generation for s in tail], [3, 4])
            self.assertEqual([(s.name, s.gene_count, s.dims) for s in client.species()],
                             [("walker2d", 17, 2), ("vertebrate3d", 93, 3)])
            names = ["genomes/%d" % i for i in range(1, 8)]
            streamed = client.list_genomes("populations/7")
            self.assertEqual([g.name for g in streamed], names)
            by_page = client.list_genomes("populations/8")
            self.assertEqual([g.name for g in by_page], names)


if __name__ == "__main__":
    unittest.main()
