"""An installed (not editable) reglab finds its MJCF assets and its compiled plugins."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_a_real_install_finds_its_mjcf_and_plugins(tmp_path):
    target = tmp_path / "site"
    build = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--quiet",
            "--no-deps",
            "--no-build-isolation",
            "--target",
            str(target),
            str(ROOT),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert build.returncode == 0, build.stderr[-2000:]
    assert (target / "labs" / "_assets" / "mjcf" / "pendulum.xml").is_file()
    assert (target / "labs" / "libreglab_plugins.so").is_file()
    # The venv's editable install would shadow the copy under test: take its finder and the
    # source tree off the path, so `import labs` can only find the installed one.
    probe = textwrap.dedent(f"""
        import sys
        sys.meta_path[:] = [f for f in sys.meta_path if "ScikitBuild" not in type(f).__name__]
        sys.path[:] = [p for p in sys.path if p.rstrip("/") != {str(ROOT)!r}]
        import labs, labs.assets, labs.plugins
        lab = labs.load_lab("pendulum")
        tanks = labs.load_lab("tanks")  # compiles only with the plugin library loaded
        print(labs.__file__)
        print(labs.assets.mjcf_dir())
        print(labs.plugins.load_plugins())
        print(lab.model.nbody, tanks.model.na)
    """)
    env = {**os.environ, "PYTHONPATH": str(target)}
    out = subprocess.run(
        [sys.executable, "-c", probe], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr[-2000:]
    package, assets, plugins, nbody, na = out.stdout.split()
    assert Path(package).is_relative_to(target)
    assert Path(assets) == target / "labs" / "_assets" / "mjcf"
    assert Path(plugins) == target / "labs" / "libreglab_plugins.so"
    assert int(nbody) == 2 and int(na) == 4
