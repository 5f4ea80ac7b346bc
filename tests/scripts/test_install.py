import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))

import split_requirements  # noqa: E402


def test_the_projects_requirements_split_into_pybullets_pin_and_the_rest(tmp_path):
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    out = tmp_path / "reqs.txt"
    res = subprocess.run(
        [
            sys.executable,
            str(ROOT / "scripts" / "split_requirements.py"),
            str(out),
            "--pyproject",
            str(ROOT / "pyproject.toml"),
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    rest = out.read_text().split()
    assert res.stdout.strip() == "pybullet==3.2.7"
    assert not any(r.lower().startswith("pybullet") for r in rest)
    assert set(rest) | {"pybullet==3.2.7"} == set(project["dependencies"]) | set(
        project["optional-dependencies"]["dev"]
    )


@pytest.mark.parametrize(
    "deps",
    [["numpy"], ["pybullet>=3.2"], ["pybullet==3.2.7", "pybullet==3.2.6"], ["pybullet"]],
)
def test_a_project_that_does_not_pin_pybullet_once_is_refused(deps):
    with pytest.raises(ValueError, match="pin pybullet exactly once"):
        split_requirements.split_requirements({"project": {"dependencies": deps}})


def test_the_command_line_names_the_problem(tmp_path):
    bad = tmp_path / "pyproject.toml"
    bad.write_text('[project]\ndependencies = ["numpy"]\n')
    res = subprocess.run(
        [
            sys.executable,
            str(ROOT / "scripts" / "split_requirements.py"),
            str(tmp_path / "r.txt"),
            "--pyproject",
            str(bad),
        ],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 1 and "pin pybullet exactly once" in res.stderr
    assert not (tmp_path / "r.txt").exists()


def test_the_install_script_parses():
    subprocess.run(["bash", "-n", str(ROOT / "scripts" / "install_venv.sh")], check=True)
