"""Smoke tests of the off-screen images and the CLI (numbers are checked by the other tests)."""

from __future__ import annotations

import numpy as np
import pytest

from handarm.cli import build_parser, main


def test_mode_png_is_drawn(tmp_path, arm_model, arm_modes):
    from matplotlib.image import imread

    from handarm.analysis.render import displacement, p2_grid, render_mode

    modes, desc = arm_modes["shoulder_motion"]
    full = arm_model.expand(modes.shapes[:, :1], "shoulder_motion")[:, 0]
    path = render_mode(*p2_grid(arm_model), displacement(arm_model, full), tmp_path / "m.png", title="mode 1",
                       window_size=(400, 300))
    img = imread(path)
    assert img.shape[:2] == (300, 400)
    coloured = np.abs(img[..., :3] - 1.0).sum(axis=-1) > 0.1
    assert 0.02 < coloured.mean() < 0.9  # something drawn, not all background


def test_vtu_has_every_mode(tmp_path, arm_model, arm_modes):
    import meshio

    from handarm.analysis.render import displacement, read_modes_vtu, write_modes_vtu

    modes, _ = arm_modes["fixed_shoulder"]
    full = arm_model.expand(modes.shapes, "fixed_shoulder")
    m = meshio.read(write_modes_vtu(arm_model, full, modes.frequencies_hz, tmp_path / "m.vtu"))
    assert len([k for k in m.point_data if k.startswith("mode_")]) == 20
    assert m.cells[0].type == "triangle6"
    # the images step draws from the file alone: the same grid and displacement come back
    points, cells, shapes = read_modes_vtu(tmp_path / "m.vtu")
    first = next(k for k in shapes if k.startswith("mode_01_"))
    np.testing.assert_allclose(shapes[first], displacement(arm_model, full[:, 0]), rtol=1e-12, atol=0)


@pytest.mark.parametrize("command", ["mesh", "convergence", "calibrate", "modal", "images", "harmonic", "glove",
                                     "simulate", "transmissibility", "oma", "oma-check", "fidelity", "fidelity-loop",
                                     "fidelity-observed", "diagnose", "diagnose-table5", "diagnose-study", "report"])
def test_every_subcommand_has_help(command, capsys):
    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args([command, "--help"])
    assert exc.value.code == 0
    assert "usage: handarm" in capsys.readouterr().out


def test_cli_reports_bad_parameter_clearly(tmp_path, capsys):
    code = main(["mesh", "--mesh-size", "-1", "--out", str(tmp_path / "a.msh")])
    assert code == 2
    assert "mesh_size" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())
