import io

import numpy as np
import pytest
from PIL import Image

from graspclip.errors import GraspclipError
from graspclip.images import MAX_IMAGE_SIDE, decode_image, load_image


def png_bytes(array, mode=None):
    buf = io.BytesIO()
    Image.fromarray(array, mode=mode).save(buf, format="PNG")
    return buf.getvalue()


def test_reads_rgb_gray_rgba_and_16_bit(tmp_path):
    rgb = np.random.default_rng(0).integers(0, 255, (12, 9, 3), dtype=np.uint8)
    path = tmp_path / "x.png"
    path.write_bytes(png_bytes(rgb))
    assert np.array_equal(load_image(path), rgb)
    assert decode_image(png_bytes(rgb[..., 0])).shape == (12, 9)
    assert decode_image(png_bytes(np.dstack([rgb, rgb[..., :1]]))).shape == (12, 9, 4)
    deep = (np.arange(12 * 9, dtype=np.uint16).reshape(12, 9) * 600)
    out = decode_image(png_bytes(deep))
    assert out.dtype == np.uint16 and np.array_equal(out, deep)


def test_bad_files_name_the_problem(tmp_path):
    with pytest.raises(GraspclipError, match="no such image"):
        load_image(tmp_path / "missing.png")
    (tmp_path / "empty.png").write_bytes(b"")
    with pytest.raises(GraspclipError, match="empty"):
        load_image(tmp_path / "empty.png")
    (tmp_path / "junk.png").write_bytes(b"not an image at all")
    with pytest.raises(GraspclipError, match="junk.png: not a readable image"):
        load_image(tmp_path / "junk.png")
    truncated = png_bytes(np.zeros((64, 64, 3), np.uint8))[:60]
    with pytest.raises(GraspclipError, match="not a readable"):
        decode_image(truncated)


def test_huge_images_refused_before_decoding():
    # A 1-bit PNG header claiming a huge canvas compresses to a few bytes.
    big = Image.new("1", (MAX_IMAGE_SIDE + 1, 8))
    buf = io.BytesIO()
    big.save(buf, format="PNG")
    with pytest.raises(GraspclipError, match="largest side"):
        decode_image(buf.getvalue())
