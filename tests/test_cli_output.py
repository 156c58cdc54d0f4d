"""`tetsprite render`: formats by extension, movies, transparent PNG, look and camera options."""

import json

import numpy as np
import pytest

from tetsprite import sorter
from tetsprite.cli import build_parser, main
from tetsprite.renderer.exact import render_reference
from tetsprite.renderer.image import image_error
from tetsprite.renderer.opacity import transfer_function
from tetsprite.sorter.named_views import named_view

pytestmark = pytest.mark.gl


def write_mesh(tmp_path):
    import meshio
    pts, tets = sorter.grid_tets(3)
    path = tmp_path / "grid.vtu"
    meshio.write(str(path), meshio.Mesh(pts, [("tetra", tets)],
                                        point_data={"f": pts[:, 0] + pts[:, 1]}))
    return path


def test_npy_is_the_contract_image_and_matches_the_reference(tmp_path):
    path = write_mesh(tmp_path)
    out = tmp_path / "img.npy"
    assert main(["render", str(path), "--size", "32x24", "--view", "-y", "--clim", "0,2",
                 "--opacity", "0.7", "--unit-distance", "0.5", "--tf", "gray", "-o", str(out)]) == 0
    img = np.load(out)
    assert img.dtype == np.float32 and img.shape == (24, 32, 4)
    mesh = sorter.read_mesh(path)
    tf = transfer_function((0, 2), "gray", opacity=0.7, unit_distance=0.5)
    ref = render_reference(mesh, "f", tf, named_view(mesh, "-y", 32 / 24), 32, 24)
    err = image_error(img, ref)
    assert err["rmse_255"] <= 0.5 and err["max_255"] <= 4.0, err


def test_formats_by_extension_and_refusals(tmp_path, capsys):
    from PIL import Image
    path = write_mesh(tmp_path)
    base = ["render", str(path), "--size", "24x24"]
    assert main(base + ["-o", str(tmp_path / "a.jpg")]) == 0
    assert Image.open(tmp_path / "a.jpg").format == "JPEG"
    assert main(base + ["--transparent", "-o", str(tmp_path / "t.png")]) == 0
    im = Image.open(tmp_path / "t.png")
    assert im.mode == "RGBA" and np.asarray(im)[..., 3].min() < 255
    capsys.readouterr()
    assert main(base + ["-o", str(tmp_path / "a.tiff")]) == 1
    err = capsys.readouterr().err
    assert "cannot write .tiff" in err and ".png" in err and not (tmp_path / "a.tiff").exists()
    assert main(base + ["-o", str(tmp_path / "one.mp4")]) == 1
    assert "needs --orbit N or --all-steps" in capsys.readouterr().err


def test_orbit_is_one_movie(tmp_path):
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    from PIL import Image
    path = write_mesh(tmp_path)
    out = tmp_path / "spin.mp4"
    assert main(["render", str(path), "--size", "32x32", "--orbit", "5", "--fps", "12",
                 "--elevation", "20", "-o", str(out)]) == 0
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = next(reader)
    assert meta["fps"] == 12 and sum(1 for _ in reader) == 5
    assert not list(tmp_path.glob("spin_*"))                  # no stray frames
    assert main(["render", str(path), "--size", "24x24", "--orbit", "3", "-o",
                 str(tmp_path / "o.gif")]) == 0
    assert Image.open(tmp_path / "o.gif").n_frames == 3


def test_paraview_preset_file_and_inline(tmp_path):
    path = write_mesh(tmp_path)
    preset = [{"Name": "p", "RGBPoints": [0, 0, 0, 1, 1, 1, 0, 0], "Points": [0, 0, 0.5, 0, 1, 1, 0.5, 0]}]
    pfile = tmp_path / "p.json"
    pfile.write_text(json.dumps(preset))
    outs = []
    for spec in (str(pfile), json.dumps(preset)):
        out = tmp_path / f"p{len(outs)}.npy"
        assert main(["render", str(path), "--size", "16x16", "--tf", spec, "-o", str(out)]) == 0
        outs.append(np.load(out))
    np.testing.assert_array_equal(outs[0], outs[1])
    assert outs[0][..., 0].max() > 0.01 and outs[0][..., 2].max() > 0.01    # both ends of the preset
    assert main(["render", str(path), "--tf", "{bad", "-o", str(tmp_path / "x.png")]) == 1


def test_camera_options_change_the_picture(tmp_path):
    path = write_mesh(tmp_path)
    base = ["render", str(path), "--size", "24x24", "--view", "iso"]
    imgs = {}
    for name, extra in {"plain": [], "zoom": ["--zoom", "2"], "roll": ["--roll", "90"],
                        "up": ["--up", "1,0,0"]}.items():
        out = tmp_path / f"{name}.npy"
        assert main(base + extra + ["-o", str(out)]) == 0
        imgs[name] = np.load(out)
    for k in ("zoom", "roll", "up"):
        assert image_error(imgs[k], imgs["plain"])["max_255"] > 20, k
    # the zoomed image covers more pixels
    assert (imgs["zoom"][..., 3] > 0.01).sum() > (imgs["plain"][..., 3] > 0.01).sum()
    assert main(["render", str(path), "--size", "16x16", "--elevation", "30", "-o",
                 str(tmp_path / "e.png")]) == 0


def test_every_render_option_has_help_with_its_default():
    parser = build_parser()
    render = parser._subparsers._group_actions[0].choices["render"]
    text = render.format_help()
    for opt in ("--clim", "--opacity", "--unit-distance", "--log", "--zoom", "--up", "--roll",
                "--fps", "--transparent", "--all-steps", "--step", "--time"):
        assert opt in text, opt
    assert "(default: linear)" in text and "(default: 10.0)" in text
    for action in render._actions:
        assert action.help, action.dest


def test_scalar_bar_drawn_on_the_right(tmp_path):
    pytest.importorskip("matplotlib")
    path = write_mesh(tmp_path)
    base = ["render", str(path), "--size", "160x120", "--view", "iso"]
    assert main(base + ["-o", str(tmp_path / "plain.npy")]) == 0
    assert main(base + ["--scalar-bar", "-o", str(tmp_path / "bar.npy")]) == 0
    plain, bar = np.load(tmp_path / "plain.npy"), np.load(tmp_path / "bar.npy")
    assert bar.shape == plain.shape and bar.dtype == np.float32
    diff = np.abs(bar - plain).max(axis=(0, 2))
    assert diff[-60:].max() > 0.5 and diff[:40].max() == 0     # the bar, and only the bar
    assert (bar[..., :3] <= bar[..., 3:] + 1e-6).all()          # still premultiplied
