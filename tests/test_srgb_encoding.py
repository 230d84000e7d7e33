"""encode_srgb8 is colour-science's sRGB encoding, quantised, without importing colour-science:
colour itself is the second method, on random values and on the edges of each branch."""

import colour
import numpy as np

from raylab.output import encode_srgb8


def _by_colour(linear):
    linear = np.nan_to_num(np.asarray(linear, dtype=np.float64), nan=0.0)
    encoded = colour.cctf_encoding(np.clip(linear, 0.0, 1.0), function="sRGB")
    return np.round(np.clip(encoded, 0.0, 1.0) * 255.0).astype(np.uint8)


def test_encode_srgb8_is_colour_s_on_random_and_edge_values():
    rng = np.random.default_rng(20)
    knee = 0.0031308
    edges = np.array([0.0, -0.0, 5e-324, 1e-310, knee, np.nextafter(knee, 0), np.nextafter(knee, 1), 1.0,
                      np.nextafter(1.0, 0), 1.5, -0.25, np.inf, -np.inf, np.nan, 0.5, 0.18])
    # values whose 8-bit code sits on a rounding boundary: linear of (k + 0.5) / 255 in sRGB
    codes = (np.arange(255) + 0.5) / 255.0
    boundaries = np.where(codes <= 0.04045, codes / 12.92, ((codes + 0.055) / 1.055) ** 2.4)
    around = np.concatenate([boundaries, np.nextafter(boundaries, 0), np.nextafter(boundaries, 1)])
    values = np.concatenate([rng.random(3 * 200_000), rng.random(3000) * 0.01, edges, around])
    values = values[: values.size - values.size % 3].reshape(-1, 1, 3)
    np.testing.assert_array_equal(encode_srgb8(values), _by_colour(values))
    as32 = values.astype(np.float32)
    np.testing.assert_array_equal(encode_srgb8(as32), _by_colour(as32))


def test_encode_srgb8_by_hand():
    """0 -> 0, 1 -> 255, 0.18 -> round(255 (1.055 · 0.18^(1/2.4) − 0.055)) = 118, NaN -> 0."""
    out = encode_srgb8(np.array([[[0.0, 1.0, 0.18], [np.nan, 2.0, -1.0]]]))
    assert out.tolist() == [[[0, 255, 118], [0, 255, 0]]]


def test_encode_srgb8_leaves_its_input_as_it_was():
    """It works in place on its own copy: the caller's float64 and float32 arrays are untouched."""
    for dtype in (np.float64, np.float32):
        image = np.array([[[np.nan, -0.5, 0.001], [0.5, 2.0, np.inf]]], dtype=dtype)
        before = image.copy()
        encode_srgb8(image)
        np.testing.assert_array_equal(image, before)


def test_png_bytes_hold_the_encoded_pixels_at_the_stated_zlib_level():
    """The PNG decodes to encode_srgb8's pixels exactly, and its zlib stream's header says the
    level band of PNG_COMPRESS_LEVEL (RFC 1950 FLEVEL: 0 for levels 0-1, 1 for 2-5, 2 for 6,
    3 for 7-9)."""
    import io
    import struct

    from PIL import Image

    from raylab.output import PNG_COMPRESS_LEVEL, png_bytes

    rng = np.random.default_rng(3)
    image = np.where(rng.random((40, 56, 1)) < 0.3, 0.05, rng.random((40, 56, 3))).astype(np.float32)
    data = png_bytes(image)
    with Image.open(io.BytesIO(data)) as png:
        np.testing.assert_array_equal(np.asarray(png.convert("RGB")), encode_srgb8(image))
    at = data.index(b"IDAT")
    assert struct.unpack(">I", data[at - 4:at])[0] > 2
    flevel = data[at + 5] >> 6  # the zlib header's second byte, after the chunk type
    band = 0 if PNG_COMPRESS_LEVEL < 2 else 1 if PNG_COMPRESS_LEVEL < 6 else 2 if PNG_COMPRESS_LEVEL == 6 else 3
    assert flevel == band


def test_encode_srgb8_gives_the_same_codes_whatever_its_block_size(monkeypatch):
    """Blocks of 7 values (not a multiple of 3, nor of any row) against one block of everything,
    on shapes 0-d to 3-d and a non-contiguous view: the same codes, the input's shape."""
    import raylab.output

    rng = np.random.default_rng(11)
    image = np.concatenate([rng.random((9, 5, 3)) * 1.2 - 0.1, np.full((1, 5, 3), np.nan)]).astype(np.float32)
    cases = [image, image.transpose(1, 0, 2), image[::2, ::-1], image[0, 0, 0], image.reshape(-1)[:10]]
    monkeypatch.setattr(raylab.output, "SRGB_BLOCK", 10**9)
    whole = [encode_srgb8(case) for case in cases]
    monkeypatch.setattr(raylab.output, "SRGB_BLOCK", 7)
    for case, want in zip(cases, whole):
        got = encode_srgb8(case)
        assert got.shape == np.shape(case) and got.dtype == np.uint8
        np.testing.assert_array_equal(got, want)
