"""A small Python client of the evo.v1 API (proto/evo/v1/evo.proto).

Run with Debian's /usr/bin/python3 (python3-grpcio and python3-protobuf). The
generated stubs (evo/v1/evo_pb2.py, evo_pb2_grpc.py) come from the CMake
target evo_proto_python; they are found, in this order, in:

  1. the directory given to load_stubs() / connect(stubs=...),
  2. $EVO_PY_STUBS,
  3. <repo>/build/proto/python, then any <repo>/build*/proto/python,

where <repo> is two levels above this file (client/python/..).

    import evo_client
    client = evo_client.connect("127.0.0.1:50051", token=os.environ["EVO_TOKEN"])
    population = client.create_population("walker2d", size=20, seed=1)
    for progress in client.evolve(population.name, generations=5):
        print(evo_client.format_progress(progress))
    best = client.best_genome(population.name)

Every call takes timeout= (seconds; None: no deadline). Errors are
grpc.RpcError; error_line(e) gives "CODE_NAME: message".
"""

import glob
import os
import sys

import grpc

_REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

pb = None  # evo.v1.evo_pb2, once load_stubs() ran
pb_grpc = None  # evo.v1.evo_pb2_grpc


def _stub_dirs(stubs):
    if stubs:
        yield stubs
    if os.environ.get("EVO_PY_STUBS"):
        yield os.environ["EVO_PY_STUBS"]
    yield os.path.join(_REPO, "build", "proto", "python")
    for path in sorted(glob.glob(os.path.join(_REPO, "build*", "proto", "python"))):
        yield path


def load_stubs(stubs=None):
    """Imports the generated evo.v1 modules (see the module doc for where)."""
    global pb, pb_grpc
    if pb is not None:
        return
    tried = []
    for path in _stub_dirs(stubs):
        tried.append(path)
        if os.path.isfile(os.path.join(path, "evo", "v1", "evo_pb2.py")):
            if path not in sys.path:
                sys.path.insert(0, path)
            from evo.v1 import evo_pb2, evo_pb2_grpc  # noqa: E402

            pb, pb_grpc = evo_pb2, evo_pb2_grpc
            return
    raise ImportError(
        "evo.v1 Python stubs not found (build the CMake target evo_proto_python, "
        "or pass --stubs DIR / set EVO_PY_STUBS); looked in: " + ", ".join(tried)
    )


def error_line(error):
    """'CODE_NAME: message' for a grpc.RpcError."""
    return "%s: %s" % (error.code().name, error.details())


def format_progress(p):
    """One line per EvolutionProgress, as `evo evolve` prints without a terminal."""
    line = "%s generation %d/%d evaluated %d/%d" % (
        p.population, p.generation, p.target_generation, p.evaluated, p.members)
    if p.evaluated > 0:
        line += " best %.6f mean %.6f" % (p.best_fitness, p.mean_fitness)
    line += " state " + pb.EvolutionState.Name(p.state)
    return line


def fitness_path(points, times=None):
    """A FitnessPath from points [(x, y), ...] or [(x, y, z), ...] in standing
    heights (docs/model.md 5.8), and optionally one time per point."""
    path = pb.FitnessPath(points=[float(v) for p in points for v in p])
    if times is not None:
        path.times.extend(float(t) for t in times)
    return path


def format_genes(genes):
    """Comma-separated, each the shortest text that reads back as the same double."""
    return ",".join(repr(float(g)) for g in genes)


class Client:
    """The Evo service, one method per RPC plus a few helpers."""

    def __init__(self, channel):
        self.channel = channel
        self.stub = pb_grpc.EvoStub(channel)

    def close(self):
        self.channel.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # --- Raw RPCs: a request message in, a response (or an iterator) out.
    def call(self, method, request, timeout=None):
        """Any RPC by name, e.g. call("GetGenome", pb.GetGenomeRequest(name=...))."""
        return getattr(self.stub, method)(request, timeout=timeout)

    # --- Helpers
    def server_status(self, timeout=None):
        return self.stub.GetServerStatus(pb.GetServerStatusRequest(), timeout=timeout)

    def species(self, timeout=None):
        """The species the server breeds (SpeciesInfo: name, gene_count, dims, description)."""
        return list(self.stub.ListSpecies(pb.ListSpeciesRequest(), timeout=timeout).species)

    def evaluate(self, species, genes, include_trace=False, timeout=None,
                 fitness_path=None, **settings):
        """fitness_path (fitness_path()'s): also score the head against it
        (metrics.path_error)."""
        request = pb.EvaluateRequest(
            species=species, genes=genes, include_trace=include_trace,
            settings=pb.SimulationSettings(**settings))
        if fitness_path is not None:
            request.fitness_path.CopyFrom(fitness_path)
        return self.stub.Evaluate(request, timeout=timeout)

    def create_population(self, species, size, seed, display_name="",
                          fitness=None, timeout=None, breeding=None, settings=None,
                          fitness_path=None, map_elites=None):
        """fitness_path (fitness_path()'s): breed heads that follow it
        (FOLLOW_PATH, the fitness when none is given). map_elites (a
        pb.MapElitesSettings, or True for the default grid): breed as a map of
        gaits."""
        request = pb.CreatePopulationRequest(
            species=species, size=size, seed=seed, display_name=display_name)
        if map_elites is True:
            request.map_elites.SetInParent()
        elif map_elites:
            request.map_elites.CopyFrom(map_elites)
        if fitness_path is not None:
            request.fitness_path.CopyFrom(fitness_path)
            if fitness is None:
                fitness = pb.FOLLOW_PATH
        if fitness is not None:
            request.fitness = fitness
        if breeding is not None:
            request.breeding.CopyFrom(breeding)
        if settings is not None:
            request.settings.CopyFrom(settings)
        return self.stub.CreatePopulation(request, timeout=timeout)

    def get_population(self, name, timeout=None):
        return self.stub.GetPopulation(pb.GetPopulationRequest(name=name), timeout=timeout)

    def generation_stats(self, population, start_generation=0, timeout=None):
        """GenerationStats of every generation from start_generation to the
        newest (best, mean, quartiles and worst fitness), following pages."""
        request = pb.ListGenerationStatsRequest(
            population=population, start_generation=start_generation)
        while True:
            page = self.stub.ListGenerationStats(request, timeout=timeout)
            yield from page.generations
            if not page.next_start_generation:
                return
            request.start_generation = page.next_start_generation

    def get_genome(self, name, timeout=None):
        return self.stub.GetGenome(pb.GetGenomeRequest(name=name), timeout=timeout)

    def list_genomes(self, population, timeout=None, **fields):
        """Every genome of the listing, from one StreamGenomes stream (page by
        page from an evod without it). fields: generation, order, state...
        timeout bounds the whole stream."""
        request = pb.ListGenomesRequest(population=population, **fields)
        delivered = False
        try:
            for page in self.stub.StreamGenomes(request, timeout=timeout):
                delivered = True
                yield from page.genomes
            return
        except grpc.RpcError as e:
            if delivered or e.code() != grpc.StatusCode.UNIMPLEMENTED:
                raise
        while True:
            page = self.stub.ListGenomes(request, timeout=timeout)
            yield from page.genomes
            if not page.next_page_token:
                return
            request.page_token = page.next_page_token

    def best_genome(self, population, generation=None, timeout=None):
        """The fittest evaluated genome (of one generation, or of all); None if none."""
        request = pb.ListGenomesRequest(
            population=population, order=pb.BY_FITNESS, page_size=1)
        if generation is not None:
            request.generation = generation
        page = self.stub.ListGenomes(request, timeout=timeout)
        return page.genomes[0] if page.genomes else None

    def evolve(self, population, generations, detach=False, timeout=None):
        """Iterates over EvolutionProgress messages until the target is reached.

        Stopping the iteration (or cancel() on it) leaves the run going on
        server-side."""
        request = pb.EvolveRequest(
            population=population, generations=generations, detach=detach)
        return self.stub.Evolve(request, timeout=timeout)

    def watch(self, population, timeout=None):
        return self.stub.WatchEvolution(
            pb.WatchEvolutionRequest(population=population), timeout=timeout)

    def cancel_evolution(self, population, timeout=None):
        return self.stub.CancelEvolution(
            pb.CancelEvolutionRequest(population=population), timeout=timeout)

    def trace(self, genome, frame_rate=None, timeout=None,
              position_resolution=None):
        """(TraceHeader, times, positions) of a stored genome's motion;
        position_resolution (e.g. 0.001): times and positions rounded to it."""
        request = pb.GetTraceRequest(genome=genome)
        if frame_rate is not None:
            request.frame_rate = frame_rate
        if position_resolution is not None:
            request.position_resolution = position_resolution
        header, times, positions = None, [], []
        for chunk in self.stub.GetTrace(request, timeout=timeout):
            if chunk.HasField("header"):
                header = chunk.header
            else:
                times.extend(chunk.frames.times)
                positions.extend(chunk.frames.positions)
        return header, times, positions


    # --- Breeding sessions
    def create_session(self, population, vote_weight=None, picks_only=False,
                       brood_size=0, timeout=None):
        request = pb.CreateSessionRequest(
            population=population, picks_only=picks_only, brood_size=brood_size)
        if vote_weight is not None:
            request.vote_weight = vote_weight
        return self.stub.CreateSession(request, timeout=timeout)

    def join_session(self, join_code, timeout=None):
        return self.stub.JoinSession(
            pb.JoinSessionRequest(join_code=join_code), timeout=timeout)

    def rotate_join_code(self, session, timeout=None):
        """A new join code for the session (owner only); the old one stops working."""
        return self.stub.RotateJoinCode(
            pb.RotateJoinCodeRequest(session=session), timeout=timeout)

    def brood(self, session, timeout=None):
        """Every member of the current generation, with its vote tallies."""
        request = pb.ListBroodRequest(session=session, page_size=1000)
        while True:
            page = self.stub.ListBrood(request, timeout=timeout)
            yield from page.brood
            if not page.next_page_token:
                return
            request.page_token = page.next_page_token

    def vote(self, session, genome, value, timeout=None):
        """value: +1, -1, or 0 to withdraw."""
        return self.stub.Vote(
            pb.VoteRequest(session=session, genome=genome, value=value),
            timeout=timeout)

    def advance(self, session, expected_generation, timeout=None):
        return self.stub.Advance(
            pb.AdvanceRequest(session=session,
                              expected_generation=expected_generation),
            timeout=timeout)

    def watch_session(self, session, after_event=0, timeout=None):
        """Iterates over SessionEvent messages (a SNAPSHOT first) until
        cancelled or the server ends the stream."""
        return self.stub.WatchSession(
            pb.WatchSessionRequest(session=session, after_event=after_event),
            timeout=timeout)

    # --- The gallery
    def publish(self, genome, title, timeout=None):
        return self.stub.Publish(
            pb.PublishRequest(genome=genome, title=title), timeout=timeout)

    def gallery(self, species="", timeout=None):
        """Every published genome, newest first."""
        request = pb.ListGalleryRequest(species=species, page_size=1000)
        while True:
            page = self.stub.ListGallery(request, timeout=timeout)
            yield from page.entries
            if not page.next_page_token:
                return
            request.page_token = page.next_page_token

    def branch(self, source, size=0, seed=0, display_name="", timeout=None):
        """A new population from a gallery entry or a readable genome."""
        return self.stub.Branch(
            pb.BranchRequest(source=source, size=size, seed=seed,
                             display_name=display_name), timeout=timeout)

    def gait_map(self, population, x=None, y=None, through_generation=None,
                 timeout=None):
        """The map of gaits (GaitMap): x and y are pb.GaitMapAxis (unset: the
        population's grid, or displacement by head height)."""
        request = pb.GetGaitMapRequest(population=population)
        if x is not None:
            request.x.CopyFrom(x)
        if y is not None:
            request.y.CopyFrom(y)
        if through_generation is not None:
            request.through_generation = through_generation
        return self.stub.GetGaitMap(request, timeout=timeout)

    def transplant(self, body, motor, timeout=None):
        """Clip a behaviour: a child with `body`'s body and `motor`'s motor
        program (any species), stored in body's population (a Genome)."""
        return self.stub.Transplant(
            pb.TransplantRequest(body=body, motor=motor), timeout=timeout).child


class _BearerToken(grpc.UnaryUnaryClientInterceptor,
                   grpc.UnaryStreamClientInterceptor,
                   grpc.StreamUnaryClientInterceptor,
                   grpc.StreamStreamClientInterceptor):
    """Adds "authorization: Bearer TOKEN" to every call's metadata."""

    def __init__(self, token):
        self._entry = ("authorization", "Bearer " + token)

    def _details(self, details):
        metadata = list(details.metadata or []) + [self._entry]
        return details._replace(metadata=metadata) if hasattr(
            details, "_replace") else _CallDetails(details, metadata)

    def intercept_unary_unary(self, continuation, details, request):
        return continuation(self._details(details), request)

    def intercept_unary_stream(self, continuation, details, request):
        return continuation(self._details(details), request)

    def intercept_stream_unary(self, continuation, details, requests):
        return continuation(self._details(details), requests)

    def intercept_stream_stream(self, continuation, details, requests):
        return continuation(self._details(details), requests)


class _CallDetails(grpc.ClientCallDetails):
    def __init__(self, details, metadata):
        self.method = details.method
        self.timeout = details.timeout
        self.metadata = metadata
        self.credentials = details.credentials
        self.wait_for_ready = getattr(details, "wait_for_ready", None)
        self.compression = getattr(details, "compression", None)


def connect(address=None, stubs=None, ready_timeout=None, token=None,
            tls_ca=None):
    """A Client of the server at address ("host:port"; default $EVO_SERVER or
    127.0.0.1:50051). token: the API token from `evod user add` (default
    $EVO_TOKEN), sent as "authorization: Bearer TOKEN" on every call. tls_ca: a
    PEM file of certificates to trust; with it the channel is TLS, without it
    plaintext. With ready_timeout (seconds), waits for the connection and
    raises grpc.FutureTimeoutError if the server does not answer in time."""
    load_stubs(stubs)
    address = address or os.environ.get("EVO_SERVER") or "127.0.0.1:50051"
    token = token or os.environ.get("EVO_TOKEN")
    options = [("grpc.max_receive_message_length", 256 << 20)]
    if tls_ca:
        with open(tls_ca, "rb") as pem:
            credentials = grpc.ssl_channel_credentials(root_certificates=pem.read())
        channel = grpc.secure_channel(address, credentials, options=options)
    else:
        channel = grpc.insecure_channel(address, options=options)
    if ready_timeout is not None:
        grpc.channel_ready_future(channel).result(timeout=ready_timeout)
    if token:
        channel = grpc.intercept_channel(channel, _BearerToken(token))
    return Client(channel)


# --- Scaffolding shared by command-line programs (example.py, session_example.py)

def add_connection_args(parser):
    """--server, --token, --tls-ca, --stubs and --timeout on an argparse parser."""
    parser.add_argument(
        "--server", default=os.environ.get("EVO_SERVER") or "127.0.0.1:50051",
        help="HOST:PORT of evod (default $EVO_SERVER, else 127.0.0.1:50051)")
    parser.add_argument(
        "--token", default=os.environ.get("EVO_TOKEN"),
        help="API token from `evod user add` (default $EVO_TOKEN)")
    parser.add_argument("--tls-ca", default=None,
                        help="PEM certificates to trust: connect with TLS")
    parser.add_argument("--stubs", default=None,
                        help="directory holding evo/v1/evo_pb2.py")
    parser.add_argument("--timeout", type=float, default=60,
                        help="deadline of each call, seconds (default 60)")


def run_program(name, args, run):
    """Loads the stubs, connects as add_connection_args's flags say and returns
    run(client, args); exit code 2 without stubs, 1 on a gRPC error (printed as
    "NAME: CODE_NAME: message" on stderr)."""
    try:
        load_stubs(args.stubs)
    except ImportError as error:
        print("%s: %s" % (name, error), file=sys.stderr)
        return 2
    try:
        with connect(args.server, token=args.token, tls_ca=args.tls_ca) as client:
            return run(client, args)
    except grpc.RpcError as error:
        print("%s: %s" % (name, error_line(error)), file=sys.stderr)
        return 1
