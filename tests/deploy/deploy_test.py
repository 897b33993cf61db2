"""The deployment files of docs/deploy against a real evod.

The compose file and the Kubernetes manifests are read with PyYAML and checked
for agreement with each other (ports, the evaluators' name, the token's path,
probes, metrics annotations). Then their very command lines run as processes,
with only addresses and paths rewritten to loopback ports and temporary files:
two evaluators and a coordinator that needs an API token, which breeds a
population through them with the evo command line. And runtime-packages.sh,
which the Dockerfile uses, must name a package for every library evod loads.

The PostgreSQL coordinator's command line runs against a fresh database of
the tests' PostgreSQL (ctest's "postgres" fixture, socket directory PGDIR).

  /usr/bin/python3 deploy_test.py ROOT EVOD EVO PGDIR
"""

import os
import re
import signal
import subprocess
import sys
import tempfile
import time
import unittest
import urllib.parse
import urllib.request

import yaml

ROOT, EVOD, EVO, PGDIR = sys.argv[1:5]
DEPLOY = os.path.join(ROOT, "docs", "deploy")


def load_all(name):
    with open(os.path.join(DEPLOY, name)) as f:
        return [d for d in yaml.safe_load_all(f) if d is not None]


def flag(command, name):
    """The value after `name` in a command list, or None."""
    if name not in command:
        return None
    return command[command.index(name) + 1]


def port_of(address):
    return int(address.rsplit(":", 1)[1])


def replace_flag(command, name, value):
    command = list(command)
    command[command.index(name) + 1] = value
    return command


class Process:
    """A running evod, started from a manifest's command line."""

    def __init__(self, command):
        # Standard error to a file: a pipe nobody reads could fill and block.
        self.stderr = tempfile.TemporaryFile(mode="w+")
        self.proc = subprocess.Popen([EVOD] + command[1:],
                                     stdout=subprocess.PIPE,
                                     stderr=self.stderr, text=True)
        self.lines = []
        deadline = time.time() + 30
        while time.time() < deadline:
            line = self.proc.stdout.readline()
            if not line:
                self.stderr.seek(0)
                raise AssertionError("evod exited: " + self.stderr.read())
            self.lines.append(line.strip())
            if line.startswith("evod listening on "):
                self.address = line.split()[-1]
                return
        raise AssertionError("evod did not start: %s" % self.lines)

    def line(self, prefix):
        for l in self.lines:
            if l.startswith(prefix):
                return l[len(prefix):]
        raise AssertionError("no line %r in %s" % (prefix, self.lines))

    def stop(self):
        self.proc.send_signal(signal.SIGTERM)
        code = self.proc.wait(timeout=30)
        self.proc.stdout.close()
        self.stderr.close()
        return code


class DeployFilesTest(unittest.TestCase):

    def setUp(self):
        self.compose = load_all("compose.yaml")[0]
        self.evaluator_docs = load_all("kubernetes/evaluators.yaml")
        self.coordinator_docs = load_all("kubernetes/coordinator.yaml")
        self.postgres_docs = load_all("kubernetes/coordinator-postgres.yaml")

    def kind(self, docs, kind):
        found = [d for d in docs if d["kind"] == kind]
        self.assertEqual(len(found), 1, kind)
        return found[0]

    def container(self, deployment):
        containers = deployment["spec"]["template"]["spec"]["containers"]
        self.assertEqual(len(containers), 1)
        return containers[0]

    def test_kubernetes_manifests_agree_with_each_other(self):
        service = self.kind(self.evaluator_docs, "Service")
        fleet = self.kind(self.evaluator_docs, "Deployment")
        coordinator = self.kind(self.coordinator_docs, "Deployment")
        evaluator = self.container(fleet)
        coord = self.container(coordinator)
        # Headless, so DNS names every pod and gRPC balances over them.
        self.assertEqual(service["spec"]["clusterIP"], "None")
        self.assertEqual(service["spec"]["selector"],
                         fleet["spec"]["template"]["metadata"]["labels"])
        listen = port_of(flag(evaluator["command"], "--listen"))
        self.assertEqual(service["spec"]["ports"][0]["port"], listen)
        namespace = service["metadata"]["namespace"]
        self.assertEqual(
            flag(coord["command"], "--evaluators"),
            "dns:///%s.%s.svc.cluster.local:%d" %
            (service["metadata"]["name"], namespace, listen))
        # One server owns the database: one replica, never two at once.
        self.assertEqual(coordinator["spec"]["replicas"], 1)
        self.assertEqual(coordinator["spec"]["strategy"]["type"], "Recreate")
        for deployment, container, token_flag in (
                (fleet, evaluator, "--token-file"),
                (coordinator, coord, "--evaluator-token-file")):
            command = container["command"]
            self.assertEqual(command[0], "evod")
            pod = deployment["spec"]["template"]
            # The token file lies in the mounted secret, the same for both.
            mounts = {m["name"]: m["mountPath"]
                      for m in container["volumeMounts"]}
            volumes = {v["name"]: v for v in pod["spec"]["volumes"]}
            token = flag(command, token_flag)
            secret_mount = [n for n, p in mounts.items()
                            if os.path.dirname(token) == p]
            self.assertEqual(len(secret_mount), 1, token)
            self.assertEqual(
                volumes[secret_mount[0]]["secret"]["secretName"],
                "evo-fleet-token")
            # Scraped where it serves its metrics; probed where it serves.
            metrics = port_of(flag(command, "--metrics"))
            self.assertEqual(
                pod["metadata"]["annotations"]["prometheus.io/port"],
                str(metrics))
            ports = {p["containerPort"] for p in container["ports"]}
            grpc_port = port_of(flag(command, "--listen"))
            self.assertIn(metrics, ports)
            self.assertIn(grpc_port, ports)
            self.assertEqual(container["readinessProbe"]["grpc"]["port"],
                             grpc_port)
        claim = self.kind(self.coordinator_docs, "PersistentVolumeClaim")
        data = [m for m in coord["volumeMounts"]
                if flag(coord["command"], "--db").startswith(m["mountPath"])]
        self.assertEqual(len(data), 1)
        volumes = {v["name"]: v
                   for v in coordinator["spec"]["template"]["spec"]["volumes"]}
        self.assertEqual(
            volumes[data[0]["name"]]["persistentVolumeClaim"]["claimName"],
            claim["metadata"]["name"])

    def test_the_compose_file_agrees_with_itself(self):
        services = self.compose["services"]
        evaluator = services["evaluator"]["command"]
        coord = services["coordinator"]["command"]
        self.assertEqual(flag(coord, "--evaluators"),
                         "dns:///evaluator:%d" %
                         port_of(flag(evaluator, "--listen")))
        self.assertGreaterEqual(services["evaluator"]["deploy"]["replicas"], 2)
        for command, token_flag, service in (
                (evaluator, "--token-file", "evaluator"),
                (coord, "--evaluator-token-file", "coordinator")):
            secret = os.path.basename(flag(command, token_flag))
            self.assertEqual(flag(command, token_flag),
                             "/run/secrets/" + secret)
            self.assertIn(secret, services[service]["secrets"])
            self.assertIn(secret, self.compose["secrets"])
        published = [p.split(":")[-1] for p in services["coordinator"]["ports"]]
        for name in ("--listen", "--http", "--metrics"):
            self.assertIn(str(port_of(flag(coord, name))),
                          [str(p) for p in published], name)
        # Published on the host's loopback only.
        for p in services["coordinator"]["ports"]:
            self.assertTrue(p.startswith("127.0.0.1:"), p)

    def test_the_prometheus_job_keeps_the_annotated_pods(self):
        job = load_all("kubernetes/prometheus-scrape.yaml")[0]["scrape_configs"][0]
        keep = job["relabel_configs"][0]
        self.assertEqual(keep["action"], "keep")
        self.assertIn("prometheus_io_scrape", keep["source_labels"][0])
        # The address rewrite puts the annotated port on the pod's address.
        rewrite = job["relabel_configs"][1]
        joined = "10.1.2.3:50052;9464"
        self.assertEqual(
            re.sub("^(?:%s)$" % rewrite["regex"],
                   rewrite["replacement"].replace("$", "\\"), joined),
            "10.1.2.3:9464")

    def run_fleet(self, evaluator_command, coordinator_command, db=None,
                  coordinators=1):
        """Runs the commands on loopback; breeds through them; stops them.

        The coordinator's --db becomes `db`, or a fresh SQLite file. With
        several coordinators (--shared-db), the population is made through the
        first, which then drives it, and evolved through the last."""
        work = tempfile.mkdtemp(prefix="evo-deploy-")
        token_file = os.path.join(work, "fleet-token")
        with open(token_file, "w") as f:
            f.write(os.urandom(32).hex() + "\n")

        def local(command, token_flag):
            command = replace_flag(command, "--listen", "127.0.0.1:0")
            command = replace_flag(command, "--metrics", "127.0.0.1:0")
            return replace_flag(command, token_flag, token_file)

        evaluators = [Process(local(evaluator_command, "--token-file"))
                      for _ in range(2)]
        db = db or os.path.join(work, "evo.db")
        token = subprocess.run([EVOD, "user", "add", "alice", "--db", db,
                                "--create"], capture_output=True, text=True,
                               check=True).stdout.strip()
        command = local(coordinator_command, "--evaluator-token-file")
        command = replace_flag(command, "--db", db)
        command = replace_flag(command, "--http", "127.0.0.1:0")
        command = replace_flag(
            command, "--evaluators",
            "ipv4:" + ",".join(e.address for e in evaluators))
        started = []
        try:
            for _ in range(coordinators):
                started.append(Process(command))
            coordinator = started[0]
            evo = [EVO, "--server", coordinator.address, "--token", token]
            subprocess.run(evo + ["population", "create", "--species",
                                  "walker2d", "--size", "30", "--seed", "5"],
                           capture_output=True, text=True, check=True)
            run = subprocess.run([EVO, "--server", started[-1].address,
                                  "--token", token, "evolve", "populations/1",
                                  "--generations", "3"],
                                 capture_output=True, text=True, timeout=120)
            self.assertEqual(run.returncode, 0, run.stderr)
            self.assertIn("done: populations/1 at generation 3/3", run.stdout)
            url = coordinator.line("evod metrics on ")
            text = urllib.request.urlopen(url, timeout=10).read().decode()
            batches = re.search(r"^evod_evaluator_batches_total (\S+)$", text,
                                re.M)
            self.assertIsNotNone(batches, text)
            self.assertGreater(float(batches.group(1)), 0)
            # Each evaluator counts the batches it answered.
            for e in evaluators:
                text = urllib.request.urlopen(e.line("evod metrics on "),
                                              timeout=10).read().decode()
                self.assertIn('method="/evo.v1.Evo/BatchEvaluate"', text)
            # Without the token the API refuses.
            refused = subprocess.run(
                [EVO, "--server", coordinator.address, "population", "list"],
                capture_output=True, text=True)
            self.assertNotEqual(refused.returncode, 0)
        finally:
            for c in started:
                self.assertEqual(c.stop(), 0)
            for e in evaluators:
                self.assertEqual(e.stop(), 0)

    def test_the_compose_command_lines_run_and_breed(self):
        services = self.compose["services"]
        self.run_fleet(services["evaluator"]["command"],
                       services["coordinator"]["command"])

    def test_the_kubernetes_command_lines_run_and_breed(self):
        self.run_fleet(
            self.container(self.kind(self.evaluator_docs,
                                     "Deployment"))["command"],
            self.container(self.kind(self.coordinator_docs,
                                     "Deployment"))["command"])

    def test_the_postgres_coordinator_agrees_and_runs(self):
        docs = self.postgres_docs
        external = [d for d in docs if d["kind"] == "Service"
                    and d["spec"].get("type") == "ExternalName"]
        self.assertEqual(len(external), 1)
        deployment = self.kind(docs, "Deployment")
        # Several coordinators share the database, so pods may come and go
        # one at a time: a stopped one hands its runs over at once.
        self.assertGreaterEqual(deployment["spec"]["replicas"], 2)
        self.assertEqual(deployment["spec"]["strategy"]["type"],
                         "RollingUpdate")
        container = self.container(deployment)
        command = container["command"]
        self.assertIn("--shared-db", command)
        uri = urllib.parse.urlsplit(flag(command, "--db"))
        self.assertEqual(uri.scheme, "postgresql")
        # The URI names the ExternalName Service by its cluster DNS name, and
        # holds no password (PGPASSWORD comes from the Secret).
        service = external[0]["metadata"]
        self.assertEqual(uri.hostname, "%s.%s.svc.cluster.local"
                         % (service["name"], service["namespace"]))
        self.assertIsNone(uri.password)
        env = {e["name"]: e for e in container["env"]}
        secret = env["PGPASSWORD"]["valueFrom"]["secretKeyRef"]["name"]
        query = urllib.parse.parse_qs(uri.query)
        self.assertEqual(query["sslmode"], ["verify-full"])
        mounts = {m["mountPath"]: m["name"]
                  for m in container["volumeMounts"]}
        ca_dir, ca_file = os.path.split(query["sslrootcert"][0])
        volumes = {v["name"]: v for v in deployment["spec"]["template"]
                   ["spec"]["volumes"]}
        ca_volume = volumes[mounts[ca_dir]]["secret"]
        self.assertEqual(ca_volume["secretName"], secret)
        self.assertEqual([i["path"] for i in ca_volume["items"]], [ca_file])
        # No volume for a database file: the database is PostgreSQL's.
        self.assertNotIn("persistentVolumeClaim",
                         str(deployment["spec"]["template"]["spec"]))
        # Its command line breeds, on a fresh database of the tests' server.
        name = "evo_deploy_%d" % os.getpid()
        subprocess.run(["psql", "-q", "-h", PGDIR, "-U", "evo", "-d",
                        "postgres", "-c", "CREATE DATABASE " + name],
                       check=True, capture_output=True, text=True)
        local_uri = "postgresql://evo@%s:5432/%s" % (
            urllib.parse.quote(PGDIR, safe=""), name)
        self.run_fleet(
            self.container(self.kind(self.evaluator_docs,
                                     "Deployment"))["command"],
            command, db=local_uri,
            coordinators=deployment["spec"]["replicas"])

    def test_runtime_packages_name_every_library_evod_loads(self):
        script = os.path.join(DEPLOY, "runtime-packages.sh")
        result = subprocess.run([script, EVOD, EVO], capture_output=True,
                                text=True)
        self.assertEqual(result.returncode, 0, result.stderr)
        packages = result.stdout.split()
        for needed in ("libgrpc++1.51", "libsqlite3-0", "libprotobuf32",
                       "libssl3", "libpq5"):
            self.assertIn(needed, packages)
        # A library that no package holds (a private copy) is named, exit 1.
        private = tempfile.mkdtemp(prefix="evo-libs-")
        sqlite = [l.split()[2] for l in subprocess.run(
            ["ldd", EVOD], capture_output=True, text=True).stdout.splitlines()
                  if "libsqlite3" in l][0]
        copy = os.path.join(private, os.path.basename(sqlite))
        with open(os.path.realpath(sqlite), "rb") as src, open(copy, "wb") as dst:
            dst.write(src.read())
        unheld = subprocess.run([script, EVOD], capture_output=True, text=True,
                                env=dict(os.environ, LD_LIBRARY_PATH=private))
        self.assertEqual(unheld.returncode, 1)
        self.assertIn("no package holds " + copy, unheld.stderr)
        # The Dockerfile copies the binaries from where scripts/build puts
        # them, and runs the script on them.
        with open(os.path.join(DEPLOY, "Dockerfile")) as f:
            dockerfile = f.read()
        self.assertIn("/src/build/server/evod /src/build/client/evo", dockerfile)
        self.assertIn("docs/deploy/runtime-packages.sh build/server/evod "
                      "build/client/evo", dockerfile)
        self.assertTrue(EVOD.endswith("build/server/evod"), EVOD)


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1], verbosity=2)
