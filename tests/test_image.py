import numpy as np
import pytest
from PIL import Image

import tetsprite.renderer.image as image_mod
from tetsprite.renderer.image import composite_over, image_error, save_gif, save_png, to_rgb8


def sample_image():
    img = np.zeros((3, 4, 4), dtype=np.float32)
    img[0, 0] = [0.5, 0.25, 0.0, 0.5]      # half-transparent orange-ish, premultiplied
    img[1, 2] = [0.2, 0.4, 0.6, 1.0]       # opaque
    img[2, 3] = [0.0, 0.0, 0.0, 1.0]       # opaque black
    return img


def test_composite_over_background():
    out = composite_over(sample_image(), (0.2, 0.4, 1.0))
    assert out.shape == (3, 4, 3) and out.dtype == np.float64
    np.testing.assert_allclose(out[0, 0], [0.5 + 0.1, 0.25 + 0.2, 0.5], rtol=1e-7)
    np.testing.assert_allclose(out[1, 2], [0.2, 0.4, 0.6], rtol=1e-7)
    np.testing.assert_allclose(out[2, 3], [0, 0, 0])
    np.testing.assert_allclose(out[0, 1], [0.2, 0.4, 1.0])                # empty: background


def test_save_png_round_trip(tmp_path):
    path = tmp_path / "out.png"
    assert save_png(sample_image(), path, background=(1, 1, 1)) == path
    with Image.open(path) as im:
        assert im.mode == "RGB" and im.size == (4, 3)
        px = np.asarray(im)
    np.testing.assert_array_equal(px, to_rgb8(sample_image(), (1, 1, 1)))
    np.testing.assert_array_equal(px[0, 0], [255, 191, 128])             # 1.0, 0.75, 0.5
    np.testing.assert_array_equal(px[0, 1], [255, 255, 255])
    np.testing.assert_array_equal(px[1, 2], [51, 102, 153])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.png"]


def test_save_png_clips_out_of_range_values(tmp_path):
    img = np.full((1, 2, 4), 0.0)
    img[0, 0] = [1.3, -0.1, 0.5, 1.0]
    save_png(img, tmp_path / "c.png")
    with Image.open(tmp_path / "c.png") as im:
        np.testing.assert_array_equal(np.asarray(im)[0, 0], [255, 0, 128])


def test_failed_write_leaves_nothing_and_keeps_old_file(tmp_path, monkeypatch):
    path = tmp_path / "keep.png"
    save_png(sample_image(), path)
    before = path.read_bytes()

    def broken(path, write):
        def failing(f):
            f.write(b"partial")
            raise OSError("disk full")
        return original(path, failing)

    original = image_mod.atomic_write
    monkeypatch.setattr(image_mod, "atomic_write", broken)
    with pytest.raises(OSError, match="disk full"):
        save_png(np.ones((2, 2, 4)), path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.png"]


def test_missing_folder_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        save_png(sample_image(), tmp_path / "nope" / "x.png")


@pytest.mark.parametrize("bad, message", [
    (np.zeros((3, 4, 3)), r"\(height, width, 4\)"),
    (np.zeros((3, 4)), r"\(height, width, 4\)"),
    (np.zeros((0, 4, 4)), r"\(height, width, 4\)"),
    (np.zeros((2, 2, 4), dtype=np.uint8), "float"),
    (np.full((2, 2, 4), np.nan), "NaN"),
])
def test_bad_images_raise(tmp_path, bad, message):
    with pytest.raises(ValueError, match=message):
        save_png(bad, tmp_path / "x.png")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("bg", [(255, 255, 255), (0, 0), (0.5, 0.5, np.nan)])
def test_bad_background_raises(bg):
    with pytest.raises(ValueError, match="background"):
        composite_over(sample_image(), bg)


def test_image_error_in_255_units():
    ref = np.zeros((2, 2, 4), dtype=np.float32)
    img = ref.copy()
    img[0, 0, 0] = 2 / 255
    img[1, 1, 3] = -1 / 255
    err = image_error(img, ref)
    assert set(err) == {"rmse_255", "max_255"}
    assert err["max_255"] == pytest.approx(2.0, rel=1e-6)
    assert err["rmse_255"] == pytest.approx(np.sqrt((4 + 1) / 16), rel=1e-6)
    assert image_error(ref, ref) == {"rmse_255": 0.0, "max_255": 0.0}
    with pytest.raises(ValueError, match="does not match"):
        image_error(np.zeros((2, 3, 4)), np.zeros((3, 2, 4)))
    with pytest.raises(ValueError, match="ref must"):
        image_error(np.zeros((2, 3, 4)), np.zeros((2, 3)))


def test_save_gif_frames(tmp_path):
    frames = []
    for k in range(3):
        f = np.zeros((5, 6, 4))
        f[:, k] = [1.0, 0.0, 0.0, 1.0]
        frames.append(f)
    path = save_gif(frames, tmp_path / "orbit.gif", duration_ms=80, background=(0, 0, 1))
    with Image.open(path) as im:
        assert im.n_frames == 3 and im.size == (6, 5)
        assert im.info["duration"] == 80
        for k in range(3):
            im.seek(k)
            rgb = np.asarray(im.convert("RGB"))
            np.testing.assert_array_equal(rgb[2, k], [255, 0, 0])
            np.testing.assert_array_equal(rgb[2, (k + 1) % 6], [0, 0, 255])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["orbit.gif"]


def test_save_gif_bad_input(tmp_path):
    with pytest.raises(ValueError, match="at least one"):
        save_gif([], tmp_path / "a.gif")
    with pytest.raises(ValueError, match="frame 1 has shape"):
        save_gif([np.zeros((2, 2, 4)), np.zeros((3, 2, 4))], tmp_path / "a.gif")
    with pytest.raises(ValueError, match="duration_ms"):
        save_gif([np.zeros((2, 2, 4))], tmp_path / "a.gif", duration_ms=0)
    assert list(tmp_path.iterdir()) == []
