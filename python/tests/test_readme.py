"""The Python page (docs/python.md) runs as written, and the sweep's --help has every flag the
page gives it."""

import re
import subprocess
import sys
from pathlib import Path

from conftest import REPO

PAGE = (Path(REPO) / "docs" / "python.md").read_text()
SECTION = PAGE[PAGE.index("# From Python") :]


def test_the_python_page_loop_runs():
    code = re.findall(r"```python\n(.*?)```", SECTION, re.S)
    assert len(code) == 4
    scope = {}
    exec(compile(code[0], "docs/python.md", "exec"), scope)
    assert not scope["env"].agents  # the loop ran to the episode's end
    credit, chosen = scope["credit"], scope["chosen"]
    assert sorted(credit) == [f"robot_{i}" for i in range(8)]
    # The robots that chose got credit that differs; the busy ones none.
    assert len(chosen) >= 2 and len({c for _, c in chosen.values()}) > 1
    assert all(credit[a] == 0.0 for a in credit if a not in chosen)


def test_the_python_page_vector_block_runs():
    code = re.findall(r"```python\n(.*?)```", SECTION, re.S)[1]
    scope = {}
    exec(compile("import numpy as np\nimport fleetcredit\n" + code, "docs/python.md", "exec"), scope)
    assert scope["obs"].shape == (16, 8, 11)
    assert scope["venv"].seeds == list(range(16))


def test_the_python_page_stable_baselines3_block_runs():
    from test_libraries import _require

    _require("torch")
    _require("stable_baselines3")
    _require("supersuit")
    code = re.findall(r"```python\n(.*?)```", SECTION, re.S)[2]
    scope = {}
    exec(compile("import fleetcredit\n" + code, "docs/python.md", "exec"), scope)
    assert scope["model"].num_timesteps >= 1024
    assert scope["vec"].num_envs == 16


def test_the_python_page_rllib_block_runs():
    from test_libraries import _require

    _require("torch")
    _require("ray.rllib")
    code = re.findall(r"```python\n(.*?)```", SECTION, re.S)[3]
    scope = {}
    exec(compile("import fleetcredit\n" + code, "docs/python.md", "exec"), scope)
    assert scope["result"]["env_runners"]["num_env_steps_sampled_lifetime"] >= 256


def test_the_sweep_help_lists_every_flag_the_python_page_uses():
    out = subprocess.run([sys.executable, "-m", "fleetcredit.sweep", "--help"], capture_output=True, text=True, check=True)
    ray = SECTION[SECTION.index("## The sweep on a Ray cluster") : SECTION.index("On a SLURM array")]
    fence = ray[ray.index("```sh") : ray.index("```", ray.index("```sh") + 5)]
    # Every flag of the driver's command line and of the prose after it ("ray start" has its own).
    driver = fence[fence.index("python -m fleetcredit.sweep") :] + ray[ray.index("```", ray.index("```sh") + 5) :]
    used = set(re.findall(r"--[a-z][a-z-]+", driver)) | set(re.findall(r"`(--[a-z-]+)", ray))
    assert {"--address", "--budgets", "--csv", "--cpus-per-task", "--max-retries", "--list-cells"} <= used
    for flag in used:
        assert flag in out.stdout, f"{flag} is in docs/python.md but not in --help"
