"""The Ray sweep on a real two-node cluster, inside a network namespace with only loopback
(so no test traffic can leave this machine): its CSV equals the Rust sweep's row for row, a
worker killed mid-run costs nothing but a retry, and a stopped sweep resumes.

Needs root (for ``ip netns``) and the Rust binary (``FLEETCREDIT_BIN``, or the release build
under ``CARGO_TARGET_DIR``). Without root the test is skipped, unless
``FLEETCREDIT_REQUIRE_RAY=1`` (as CI sets it), which makes that a failure.
"""

import os
import secrets
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from conftest import REPO

SWEEP = [
    "--scenario", "warehouse2",
    "--credit", "shared,difference",
    "--budgets", "2,40",
    "--seeds", "3..6",
    "--eval-seed", "7",
]  # fmt: skip
RUNS = 2 * 2 * 3
PORT = 6390


def without_times(text):
    """The CSV's rows without train_seconds (column 11), the one field a rerun changes."""
    rows = []
    for line in text.splitlines():
        fields = line.split(",")
        assert fields[10] == "train_seconds" or fields[0] != "scenario"
        del fields[10]
        rows.append(",".join(fields))
    return rows


def rust_binary():
    explicit = os.environ.get("FLEETCREDIT_BIN")
    if explicit:
        return explicit
    target = os.environ.get("CARGO_TARGET_DIR", os.path.join(REPO, "target"))
    path = os.path.join(target, "release", "fleetcredit")
    if not os.path.exists(path):
        pytest.fail(f"no Rust binary at {path}: build it (cargo build --release) or set FLEETCREDIT_BIN")
    return path


class Namespace:
    """A network namespace with only loopback up, and Ray nodes started in it."""

    def __init__(self, tmp):
        self.name = f"fc{os.getpid()}"
        self.tmp = tmp
        self.env = {
            **os.environ,
            "RAY_USAGE_STATS_ENABLED": "0",
            # Ray's token authentication, with a token of this test's own.
            "RAY_AUTH_TOKEN": secrets.token_hex(32),
            "PYTHONDONTWRITEBYTECODE": "1",
        }
        subprocess.run(["ip", "netns", "add", self.name], check=True)
        self.run(["ip", "link", "set", "lo", "up"])

    def cmd(self, argv):
        return ["ip", "netns", "exec", self.name, *argv]

    def run(self, argv, timeout=120, **kw):
        return subprocess.run(self.cmd(argv), env=self.env, timeout=timeout, check=True, capture_output=True, text=True, **kw)

    def start_cluster(self):
        ray = os.path.join(os.path.dirname(sys.executable), "ray")
        common = ["--num-cpus", "1", "--node-ip-address", "127.0.0.1", "--disable-usage-stats", "--object-store-memory", "80000000"]
        self.run([ray, "start", "--head", "--port", str(PORT), "--include-dashboard=false", "--temp-dir", str(self.tmp / "ray"), *common])
        self.run([ray, "start", "--address", f"127.0.0.1:{PORT}", *common])
        out = self.run([sys.executable, "-c", f"import ray; ray.init(address='127.0.0.1:{PORT}', log_to_driver=False); print(len([n for n in ray.nodes() if n['Alive']]))"])
        assert out.stdout.strip().splitlines()[-1] == "2", out.stdout + out.stderr

    def sweep(self, csv, *extra):
        return self.cmd([sys.executable, "-m", "fleetcredit.sweep", "--address", f"127.0.0.1:{PORT}", *SWEEP, "--csv", str(csv), *extra])

    def close(self):
        """Stops every process in the namespace (the Ray nodes and their workers), then
        deletes it."""
        for _ in range(3):
            pids = subprocess.run(["ip", "netns", "pids", self.name], capture_output=True, text=True).stdout.split()
            if not pids:
                break
            for pid in pids:
                try:
                    os.kill(int(pid), signal.SIGKILL)
                except ProcessLookupError:
                    pass
            time.sleep(0.5)
        subprocess.run(["ip", "netns", "delete", self.name], check=False)


@pytest.fixture
def cluster():
    if os.geteuid() != 0 or shutil.which("ip") is None:
        if os.environ.get("FLEETCREDIT_REQUIRE_RAY") == "1":
            pytest.fail("the Ray cluster test needs root and iproute2 (ip netns)")
        pytest.skip("the Ray cluster test needs root and iproute2 (ip netns)")
    tmp = Path(tempfile.mkdtemp(prefix="fcray"))
    ns = Namespace(tmp)
    try:
        ns.start_cluster()
        yield ns, tmp
    finally:
        ns.close()
        shutil.rmtree(tmp, ignore_errors=True)


def test_a_ray_sweep_on_two_nodes_writes_the_rust_sweeps_csv_and_survives_a_killed_worker(cluster):
    ns, tmp = cluster
    reference = tmp / "rust.csv"
    subprocess.run([rust_binary(), "sweep", *SWEEP, "--csv", str(reference)], check=True, capture_output=True, timeout=600, cwd=REPO)
    expected = without_times(reference.read_text())
    assert len(expected) == 1 + RUNS

    # 1. A sweep on the two nodes: the Rust sweep's CSV, and both nodes did work.
    first = tmp / "ray.csv"
    out = subprocess.run(ns.sweep(first), env=ns.env, capture_output=True, text=True, timeout=600, cwd=REPO)
    assert out.returncode == 0, out.stdout + out.stderr
    assert without_times(first.read_text()) == expected
    per_node = next(line for line in out.stdout.splitlines() if line.startswith("runs per Ray node"))
    assert per_node.count(":") == 3, per_node  # "runs per Ray node: A: n, B: m"

    # 2. A worker killed in the middle of a run: Ray retries it; no row is lost or doubled.
    second = tmp / "killed.csv"
    driver = subprocess.Popen(ns.sweep(second, "--max-retries", "2"), env=ns.env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=REPO)
    killed = None
    deadline = time.time() + 120
    try:
        while killed is None and time.time() < deadline and driver.poll() is None:
            rows = len(second.read_text().splitlines()) - 1 if second.exists() else 0
            # Once the short runs are written, a worker running one of the long ones.
            if rows >= 2:
                found = subprocess.run(["pgrep", "-f", "^ray::run_cell"], capture_output=True, text=True).stdout.split()
                if found:
                    os.kill(int(found[0]), signal.SIGKILL)
                    killed = found[0]
            time.sleep(0.02)
        log, _ = driver.communicate(timeout=600)
    finally:
        if driver.poll() is None:
            driver.kill()
    assert killed, "no run was caught running to kill"
    assert driver.returncode == 0, log
    assert "will be retried" in log, log
    assert without_times(second.read_text()) == expected

    # 3. A stopped sweep resumes: a CSV cut short (with a half row at its end) is completed
    # to the same rows, and a complete one runs nothing.
    lines = second.read_text().splitlines(keepends=True)
    (tmp / "cut.csv").write_text("".join(lines[:4]) + lines[4][:9])
    out = subprocess.run(ns.sweep(tmp / "cut.csv"), env=ns.env, capture_output=True, text=True, timeout=600, cwd=REPO)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "3 already in" in out.stdout and f"{RUNS - 3} to run" in out.stdout, out.stdout
    assert without_times((tmp / "cut.csv").read_text()) == expected
    out = subprocess.run(ns.sweep(second), env=ns.env, capture_output=True, text=True, timeout=120, cwd=REPO)
    assert out.returncode == 0 and f"{RUNS} already in" in out.stdout and "0 to run" in out.stdout, out.stdout


def test_the_sweep_refuses_bad_arguments_before_starting_ray(tmp_path):
    def run(*argv):
        return subprocess.run([sys.executable, "-m", "fleetcredit.sweep", *argv], capture_output=True, text=True, timeout=60, cwd=REPO)

    out = run("--budgets", "2", "--csv", str(tmp_path / "x.csv"), "--credit", "sharde")
    assert out.returncode == 2 and "sharde" in out.stderr, out.stderr
    out = run("--budgets", "2", "--csv", str(tmp_path / "x.csv"), "--seeds", "5..3")
    assert out.returncode == 2 and "holds no seed" in out.stderr, out.stderr
    not_a_sweep = tmp_path / "notes.csv"
    not_a_sweep.write_text("my,own,file\n")
    out = run("--budgets", "2", "--csv", str(not_a_sweep))
    assert out.returncode == 2 and "is not a sweep CSV" in out.stderr, out.stderr
    assert not_a_sweep.read_text() == "my,own,file\n"  # the user's file is untouched
    for bad, says in [
        (["--budgets", "10,10"], "budgets"),
        (["--budgets", "-5"], "outside"),
        (["--budgets", "2", "--credit", "shared,shared"], "credit"),
        (["--budgets", "2", "--eval-seed", "-1"], "outside"),
    ]:
        out = run(*bad, "--list-cells")
        assert out.returncode == 2 and says in out.stderr and "Traceback" not in out.stderr, (bad, out.stderr)
    out = run("--budgets", "2", "--seeds", "3..5", "--list-cells")
    assert out.returncode == 0 and out.stdout.splitlines()[1] == "0,shared,2,3", out.stdout
