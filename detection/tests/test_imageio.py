import cv2
import numpy as np
import pytest

from detection.imageio import ImageError, decode_image, load_image


def png(array) -> bytes:
    return cv2.imencode(".png", array)[1].tobytes()


def jpeg(array) -> bytes:
    return cv2.imencode(".jpg", array)[1].tobytes()


def test_it_loads_a_png_and_a_jpeg(tmp_path):
    img = np.full((40, 50, 3), 90, np.uint8)
    (tmp_path / "a.png").write_bytes(png(img))
    (tmp_path / "a.jpg").write_bytes(jpeg(img))
    assert load_image(tmp_path / "a.png").shape == (40, 50, 3)
    assert load_image(tmp_path / "a.jpg").shape == (40, 50, 3)


def test_a_16_bit_png_becomes_8_bit():
    img = np.full((20, 20), 65535, np.uint16)
    out = decode_image(png(img))
    assert out.dtype == np.uint8 and int(out.max()) == 255


def test_gray_decoding_gives_the_gray_of_the_colour_frame(tmp_path):
    # A JPEG's own luma plane (no chroma, no colour conversion): the weights of
    # OpenCV's BGR→gray, so the pipeline reads the levels a colour decode would give.
    rng = np.random.default_rng(3)
    img = cv2.GaussianBlur(rng.integers(0, 256, (48, 64, 3), dtype=np.uint8), (5, 5), 0)
    for encode in (jpeg, png):
        data = encode(img)
        gray = decode_image(data, gray=True)
        assert gray.shape == (48, 64) and gray.dtype == np.uint8
        reference = cv2.cvtColor(decode_image(data), cv2.COLOR_BGR2GRAY).astype(int)
        assert np.abs(gray.astype(int) - reference).max() <= 2
    (tmp_path / "a.png").write_bytes(png(np.dstack([img, np.full((48, 64), 7, np.uint8)])))  # BGRA
    assert load_image(tmp_path / "a.png", gray=True).shape == (48, 64)
    assert decode_image(png(np.full((20, 20), 65535, np.uint16)), gray=True).max() == 255  # 16-bit: scaled too


def test_a_missing_file_is_named(tmp_path):
    with pytest.raises(ImageError, match="no such file"):
        load_image(tmp_path / "nope.png")


def test_a_directory_is_not_an_image(tmp_path):
    with pytest.raises(ImageError, match="not a regular file"):
        load_image(tmp_path)


def test_text_is_not_an_image(tmp_path):
    p = tmp_path / "notes.png"
    p.write_text("hello")
    with pytest.raises(ImageError, match=r"notes\.png: not an image"):
        load_image(p)


def test_an_empty_file_is_refused():
    with pytest.raises(ImageError, match="empty"):
        decode_image(b"", "x.png")


@pytest.mark.parametrize("encode", [png, jpeg])
def test_a_truncated_image_is_refused(encode):
    data = encode(np.random.default_rng(0).integers(0, 255, (64, 64, 3), dtype=np.uint8))
    with pytest.raises(ImageError, match="truncated"):
        decode_image(data[: len(data) // 2], "cut")


def test_an_absurd_size_is_refused_before_decoding():
    # A valid PNG header claiming 100 000 × 100 000 pixels, with no pixel data.
    import struct
    import zlib

    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))

    header = chunk(b"IHDR", struct.pack(">IIBBBBB", 100_000, 100_000, 8, 0, 0, 0, 0))
    data = b"\x89PNG\r\n\x1a\n" + header + chunk(b"IEND", b"")
    with pytest.raises(ImageError, match="larger than"):
        decode_image(data, "bomb.png")


def test_a_tiny_image_is_refused():
    with pytest.raises(ImageError, match="smaller than"):
        decode_image(png(np.zeros((4, 4), np.uint8)), "tiny.png")
