"""How reglab installs: one ``reglab`` namespace, its MJCF assets and compiled plugins inside it."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
GENERIC = ("labs", "controllers", "analysis")
PIP_INSTALL = (sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation")


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Path:
    """A real (not editable) install of the checkout into a folder of its own."""
    target = tmp_path_factory.mktemp("site")
    build = subprocess.run(
        [*PIP_INSTALL, "--target", str(target), str(ROOT)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert build.returncode == 0, build.stderr[-2000:]
    return target


def test_a_wheel_installs_one_namespace(installed):
    top = {p.name for p in installed.iterdir() if not p.name.endswith(".dist-info") and p.name != "bin"}
    assert top == {"reglab"}, top
    package = installed / "reglab"
    for module in (
        "labs/pendulum.py",
        "controllers/pid.py",
        "analysis/design.py",
        "simulation/loop.py",
        "cli/commands.py",
    ):
        assert (package / module).is_file(), module
    assert (package / "_assets" / "mjcf" / "pendulum.xml").is_file()
    assert (package / "libreglab_plugins.so").is_file()


def test_the_installed_copy_finds_its_mjcf_and_plugins(installed, tmp_path):
    # The venv's editable install would shadow the copy under test: take its finder and the
    # checkout (and the folder above it, which scikit-build-core's .pth also adds) off the path.
    hidden = [str(ROOT), str(ROOT.parent)]
    probe = textwrap.dedent(f"""
        import sys
        sys.meta_path[:] = [f for f in sys.meta_path if "ScikitBuild" not in type(f).__name__]
        sys.path[:] = [p for p in sys.path if p.rstrip("/") not in {hidden!r}]
        import reglab, reglab.model.assets, reglab.model.plugins
        lab = reglab.load_lab("pendulum")
        tanks = reglab.load_lab("tanks")  # compiles only with the plugin library loaded
        print(reglab.__file__)
        print(reglab.model.assets.mjcf_dir())
        print(reglab.model.plugins.load_plugins())
        print(lab.model.nbody, tanks.model.na)
        for name in {GENERIC!r}:
            try:
                __import__(name)
            except ModuleNotFoundError:
                continue
            raise SystemExit(f"a top-level {{name}} is importable")
    """)
    env = {**os.environ, "PYTHONPATH": str(installed)}
    out = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-2000:]
    package, assets, plugins, nbody, na = out.stdout.split()
    assert Path(package).is_relative_to(installed)
    assert Path(assets) == installed / "reglab" / "_assets" / "mjcf"
    assert Path(plugins) == installed / "reglab" / "libreglab_plugins.so"
    assert int(nbody) == 2 and int(na) == 4


@pytest.mark.parametrize("name", GENERIC)
def test_no_generic_top_level_package_in_this_environment(tmp_path, name):
    # The environment `make` built (editable): the folders are reachable there, but refuse their bare names.
    out = subprocess.run([sys.executable, "-c", f"import {name}"], cwd=tmp_path, capture_output=True, text=True)
    assert out.returncode != 0
    assert "ModuleNotFoundError" in out.stderr or f"import reglab.{name}" in out.stderr, out.stderr


def test_a_students_files_named_like_ours_shadow_nothing(tmp_path):
    for name in GENERIC:
        (tmp_path / f"{name}.py").write_text(f"raise RuntimeError('the student\\'s own {name}.py was imported')\n")
    script = "import reglab\nr = reglab.run('pendulum')\nprint(r.passed)\n"
    out = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == "True", out.stderr[-2000:]
    command = [sys.executable, "-m", "reglab", "run", "tanks", "--no-record", "--json"]
    out = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-2000:]
    assert '"passed": true' in out.stdout


def test_the_license_the_package_declares_is_in_the_repository():
    declared = (ROOT / "pyproject.toml").read_text()
    assert 'license = { text = "Apache-2.0" }' in declared
    text = (ROOT / "LICENSE").read_text()
    assert "Apache License" in text and "Version 2.0, January 2004" in text and "END OF TERMS AND CONDITIONS" in text
