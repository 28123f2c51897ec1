"""environment.yml (conda) and pyproject.toml name the same dependencies."""

import re
import tomllib
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]


def _split(req):
    m = re.fullmatch(r"\s*([A-Za-z0-9_.\-]+)\s*(.*?)\s*", req)
    return m.group(1).lower().replace("_", "-"), m.group(2).replace(" ", "")


def test_environment_yml_matches_pyproject():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    wanted = dict(_split(r) for r in project["dependencies"])
    env = yaml.safe_load((ROOT / "environment.yml").read_text())
    conda, pip = [], []
    for d in env["dependencies"]:
        (pip.extend(d["pip"]) if isinstance(d, dict) else conda.append(d))
    have = dict(_split(r) for r in conda + [p for p in pip if not p.startswith("-e")])
    python = have.pop("python")
    have.pop("pip")
    assert have == wanted, "environment.yml and pyproject.toml disagree; update both together"
    assert "-e ." in pip, "environment.yml must install the library itself (pip: -e .)"
    required = project["requires-python"].removeprefix(">=")
    assert tuple(map(int, python.lstrip("=").split("."))) >= tuple(map(int, required.split(".")))


def _pins(name):
    lock = (ROOT / name).read_text()
    return {m.group(1).lower(): m.group(2) for m in re.finditer(r"^([A-Za-z0-9_.\-]+)==(\S+)", lock, re.M)}


def test_lock_files_pin_every_dependency():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    runtime, test = _pins("requirements.lock"), _pins("requirements-test.lock")
    missing = [n for n in (_split(r)[0] for r in project["dependencies"]) if n not in runtime]
    assert not missing, f"requirements.lock lacks {missing}: run `make lock`"
    names = [_split(r)[0] for r in project["dependencies"] + project["optional-dependencies"]["test"]]
    missing = [n for n in names if n not in test]
    assert not missing, f"requirements-test.lock lacks {missing}: run `make lock`"


def test_students_get_no_test_tools_and_the_same_versions():
    """`make lab` syncs requirements.lock: no pytest, xdist or playwright; `make test` the same pins and those."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    runtime, test = _pins("requirements.lock"), _pins("requirements-test.lock")
    tools = [_split(r)[0] for r in project["optional-dependencies"]["test"]]
    leaked = [n for n in tools if n in runtime and n not in {_split(r)[0] for r in project["dependencies"]}
              and n not in ("pyyaml",)]   # pyyaml: jupyter_events needs it at run time anyway
    assert not leaked, f"requirements.lock installs test tools {leaked} for students"
    assert {"pytest", "pytest-xdist", "playwright"}.isdisjoint(runtime)
    differ = {n: (v, test.get(n)) for n, v in runtime.items() if test.get(n) != v}
    assert not differ, f"the two locks pin different versions {differ}: run `make lock`"


def test_xdist_keeps_a_group_on_one_worker(tmp_path):
    """`make test` relies on --dist loadgroup to grade each round-trip class once."""
    import subprocess
    import sys

    (tmp_path / "test_groups.py").write_text(
        "import os, pytest\n"
        "@pytest.mark.parametrize('i', [pytest.param(i, marks=pytest.mark.xdist_group(f'g{i % 2}'))"
        " for i in range(8)])\n"
        "def test_where(i, tmp_path_factory):\n"
        "    out = tmp_path_factory.getbasetemp().parent.parent / f'ran-{i}'\n"
        "    out.write_text(os.environ['PYTEST_XDIST_WORKER'])\n")
    subprocess.run([sys.executable, "-m", "pytest", "-q", "-n", "2", "--dist", "loadgroup", "-p", "no:cacheprovider",
                    f"--basetemp={tmp_path / 'base'}", str(tmp_path / "test_groups.py")],
                   cwd=tmp_path, check=True, capture_output=True)
    worker = {i: (tmp_path / f"ran-{i}").read_text() for i in range(8)}
    assert len({worker[i] for i in (0, 2, 4, 6)}) == 1 and len({worker[i] for i in (1, 3, 5, 7)}) == 1, (
        f"xdist split a group across workers ({worker}): pin a pytest/pytest-xdist pair that honours xdist_group")
