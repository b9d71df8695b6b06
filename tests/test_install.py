"""A normal (non-editable) install runs the main job from any folder.

Builds a wheel from a copy of the sources, installs it into a fresh venv (dependencies
come from this environment's site-packages through a .pth line, so nothing is fetched)
and runs the installed console scripts from an unrelated folder.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.slow


def _copy_sources(dest: Path) -> None:
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for pkg in ("herdteam", "fake_massim"):
        shutil.copytree(ROOT / pkg, dest / pkg, ignore=ignore)
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, dest / name)


def _fresh_venv(where: Path) -> Path:
    venv.EnvBuilder(with_pip=False).create(where)
    site = next((where / "lib").glob("python3*/site-packages"))
    # numpy and lxml from this environment, after the venv's own site-packages
    (site / "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    return where / "bin"


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    base = tmp_path_factory.mktemp("wheel")
    src = base / "src"
    _copy_sources(src)
    wheels = base / "dist"
    build = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(wheels), str(src)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert build.returncode == 0, build.stderr
    wheel = next(wheels.glob("herdteam-*.whl"))
    bin_dir = _fresh_venv(base / "venv")
    install = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "--python",
            str(bin_dir / "python"),
            "install",
            "-q",
            "--no-deps",
            str(wheel),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert install.returncode == 0, install.stderr
    return bin_dir


def _run(cmd: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(cmd, capture_output=True, text=True, timeout=180, cwd=cwd)


def test_installed_package_is_the_wheel_not_the_source_tree(
    installed: Path, tmp_path: Path
) -> None:
    out = _run(
        [str(installed / "python"), "-c", "import herdteam; print(herdteam.__file__)"], tmp_path
    )
    assert out.returncode == 0, out.stderr
    assert str(installed.parent) in out.stdout and str(ROOT) not in out.stdout


def test_installed_herdteam_match_runs_from_an_unrelated_folder(
    installed: Path, tmp_path: Path
) -> None:
    out = _run(
        [str(installed / "herdteam"), "match", "--steps", "20", "--json", "--no-record"], tmp_path
    )
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert result["steps"] == 20 and result["config"] == "map2008"


def test_installed_match_loads_the_shipped_tables(installed: Path, tmp_path: Path) -> None:
    out = _run(
        [str(installed / "herdteam"), "match", "--steps", "20", "--json", "--no-record"], tmp_path
    )
    assert out.returncode == 0, out.stderr
    tables = json.loads(out.stdout)["tables"]
    assert tables["shipped"] is True, tables
    assert str(installed.parent) in tables["file"]  # the wheel's package data
    assert tables["file"].endswith("herdteam/data/qtables-contest.npz")
    assert "tables for grid side 70" in tables["note"]  # the 2008 map's state space
    assert tables["visited_cells"] > 0 and tables["contest_epsilon"] is not None
    assert tables["command"].startswith("herdteam train --plan")
    fresh = _run(
        [str(installed / "herdteam"), "match", "--steps", "5", "--json", "--no-record",
         "--fresh"],
        tmp_path,
    )
    assert fresh.returncode == 0, fresh.stderr
    assert json.loads(fresh.stdout)["tables"]["file"] is None
    shown = _run([str(installed / "herdteam"), "tables"], tmp_path)
    assert shown.returncode == 0 and "made by: herdteam train --plan" in shown.stdout


def test_installed_plan_is_bundled(installed: Path, tmp_path: Path) -> None:
    code = (
        "from herdteam.experiments.training.plan import load_plan; "
        "print([m.label for m in load_plan('train-contest').maps])"
    )
    out = _run([str(installed / "python"), "-c", code], tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "['map2008', 'contest70', 'contest100']"


def test_installed_fake_massim_serves_a_bundled_config(installed: Path, tmp_path: Path) -> None:
    out = _run(
        [
            str(installed / "fake-massim"),
            "--config",
            "map2008",
            "--steps",
            "5",
            "--start-wait",
            "0",
            "--port",
            "0",
            "--json",
        ],
        tmp_path,
    )
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["steps"] == 5


def test_installed_team_file_is_bundled(installed: Path, tmp_path: Path) -> None:
    code = (
        "from herdteam.runtime.teamfile import load_team_file; "
        "print(len(load_team_file('team-2008').accounts))"
    )
    out = _run([str(installed / "python"), "-c", code], tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "6"


# --- the RL environment and the open policy registry, from the installed wheel ------------

PLUGIN = '''
from herdteam.policy import RandomPolicy


class Tiny(RandomPolicy):
    name = "tiny"

    def __init__(self, mood: str = "calm") -> None:
        super().__init__()
        self.mood = mood
'''


def _plugin_wheel(where: Path) -> Path:
    """A one-module distribution registering ``tiny`` in herdteam.policies, as a wheel."""
    import zipfile

    wheel = where / "tinyplug-0.1-py3-none-any.whl"
    info = "tinyplug-0.1.dist-info"
    files = {
        "tinyplug.py": PLUGIN,
        f"{info}/METADATA": "Metadata-Version: 2.1\nName: tinyplug\nVersion: 0.1\n",
        f"{info}/WHEEL": "Wheel-Version: 1.0\nGenerator: hand\nRoot-Is-Purelib: true\n"
        "Tag: py3-none-any\n",
        f"{info}/entry_points.txt": "[herdteam.policies]\ntiny = tinyplug:Tiny\n",
    }
    record = "".join(f"{name},,\n" for name in files) + f"{info}/RECORD,,\n"
    with zipfile.ZipFile(wheel, "w") as z:
        for name, text in {**files, f"{info}/RECORD": record}.items():
            z.writestr(name, text)
    return wheel


def test_installed_env_passes_pettingzoos_api_test(installed: Path, tmp_path: Path) -> None:
    pytest.importorskip("pettingzoo", reason="the optional extra 'rl' is not installed")
    doc = (ROOT / "docs" / "commands.md").read_text(encoding="utf-8")
    command = next(
        line.strip() for line in doc.splitlines() if "parallel_api_test(parallel_env(" in line
    )
    code = command.split(" -c ", 1)[1].strip("'")  # the environment's one command
    out = _run([str(installed / "python"), "-c", code], tmp_path)
    assert out.returncode == 0, out.stderr
    assert "Passed Parallel API test" in out.stdout


def test_installed_registry_takes_a_package_an_import_path_and_a_policy_file(
    installed: Path, tmp_path: Path
) -> None:
    wheel = _plugin_wheel(tmp_path)
    pip = [sys.executable, "-m", "pip", "--python", str(installed / "python")]
    add = subprocess.run([*pip, "install", "-q", "--no-deps", str(wheel)],
                         capture_output=True, text=True, timeout=300)
    assert add.returncode == 0, add.stderr
    try:
        (tmp_path / "here.py").write_text(PLUGIN.replace('"tiny"', '"here"'))
        (tmp_path / "angry.toml").write_text('policy = "tiny"\n[options]\nmood = "angry"\n')
        herdteam = str(installed / "herdteam")
        out = _run([herdteam, "check-policy", "tiny", "--steps", "14"], tmp_path)
        assert out.returncode == 0, out.stderr
        assert out.stdout.startswith("policy tiny passed")
        out = _run([herdteam, "match", "--policy", "here:Tiny", "--opponent", "angry.toml",
                    "--steps", "10", "--json", "--no-record"], tmp_path)
        assert out.returncode == 0, out.stderr
        result = json.loads(out.stdout)
        assert result["steps"] == 10 and result["policy"] == "here:Tiny"
        out = _run([herdteam, "check-policy", "here:Nothing"], tmp_path)
        assert out.returncode == 1
        assert out.stderr == "herdteam: error: policy 'here:Nothing': here has no 'Nothing'\n"
    finally:
        subprocess.run([*pip, "uninstall", "-q", "-y", "tinyplug"], capture_output=True,
                       timeout=300)
