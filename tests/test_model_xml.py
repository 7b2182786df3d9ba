"""``knee-testbed model --xml``: the MJCF written compiles to the model the testbed runs
(that it steps the same plant in a process with only mujoco: ``test_plant.py``), and a
file it did not write (or one edited since) is never replaced."""

from __future__ import annotations

import subprocess

import mujoco
import numpy as np
import pytest
from console import console

from knee_testbed.model import build_model
from knee_testbed.params import FIDELITIES, KneeParams

pytestmark = pytest.mark.slow  # see pyproject.toml's markers

FIELDS = ("jnt_range", "jnt_limited", "dof_damping", "dof_armature", "dof_frictionloss",
          "body_mass", "body_inertia", "body_ipos", "actuator_gear", "actuator_ctrlrange")  # fmt: skip


def cli(*args: str, cwd) -> subprocess.CompletedProcess[str]:
    return console("model", *args, cwd=cwd)


@pytest.mark.parametrize("fidelity", FIDELITIES)
def test_the_written_mjcf_compiles_to_the_testbeds_model(tmp_path, fidelity):
    path = tmp_path / "knee.xml"
    done = cli("--xml", str(path), "--fidelity", fidelity, "--set", "mesh_gap_deg=3", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    written = mujoco.MjModel.from_xml_path(str(path))
    built = build_model(KneeParams(mesh_gap_deg=3), fidelity)
    for field in FIELDS:
        # The builder's model holds what its MJCF says: equal, bit for bit.
        np.testing.assert_array_equal(getattr(written, field), getattr(built, field), err_msg=field)
    assert written.opt.timestep == built.opt.timestep
    assert written.opt.noslip_iterations == built.opt.noslip_iterations
    text = path.read_text()
    assert 'plugin="knee_testbed.drive_train"' in text and "mj_loadPluginLibrary" in text


def test_only_its_own_unchanged_file_is_replaced(tmp_path):
    path = tmp_path / "knee.xml"
    assert cli("--xml", str(path), cwd=tmp_path).returncode == 0
    assert cli("--xml", str(path), "--fidelity", "ideal", cwd=tmp_path).returncode == 0
    path.write_text(path.read_text() + "<!-- my note -->\n")
    before = path.read_text()
    done = cli("--xml", str(path), cwd=tmp_path)
    assert done.returncode == 2 and "nothing was touched" in done.stderr
    assert path.read_text() == before
    mine = tmp_path / "mine.xml"
    mine.write_text("<mujoco/>")
    assert cli("--xml", str(mine), cwd=tmp_path).returncode == 2
    assert mine.read_text() == "<mujoco/>"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["knee.xml", "mine.xml"]
