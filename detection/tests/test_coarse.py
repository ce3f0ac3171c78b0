import cv2
import numpy as np
import pytest

from detection.detectors.base import LazyGray, to_gray, without_ipp
from detection.detectors.coarse import candidate_scale, coarse_regions
from detection.tests import frames


@pytest.mark.parametrize(
    ("size", "scale"), [((320, 240), 1), ((640, 480), 4), ((1280, 720), 4), ((1920, 1080), 4), ((7008, 4672), 8)]
)
def test_candidates_are_found_on_a_frame_shrunk_by_a_power_of_two(size, scale):
    assert candidate_scale(*size) == scale


def test_a_lazy_gray_region_is_the_gray_of_that_region():
    image, _, _ = frames.render([frames.node_source(n) for n in frames.THREE_NODES], level=600.0)
    gray, lazy = to_gray(image), LazyGray(image)
    assert lazy.shape == gray.shape
    assert np.array_equal(lazy[100:180, 200:330], gray[100:180, 200:330])
    assert np.array_equal(lazy[::7, ::5], gray[::7, ::5])


def test_a_gray_frame_is_read_in_place():
    grey = np.zeros((48, 64), np.uint8)
    lazy = LazyGray(grey)
    assert np.shares_memory(lazy[4:10, 5:20], grey)


def test_the_coarse_map_of_a_colour_frame_matches_that_of_its_gray():
    image, objects, _ = frames.render([frames.node_source(n) for n in frames.THREE_NODES], level=600.0)
    (colour, in_colour), (grey, in_grey) = (
        coarse_regions(LazyGray(im), 1.0, 0.3, 12) for im in (image, to_gray(image))
    )
    assert colour.scale == grey.scale == 4
    assert colour.noise == pytest.approx(grey.noise, rel=0.5)
    assert colour.peak == pytest.approx(grey.peak, rel=0.1)
    regions = [stats[1:] * coarse.scale for coarse, (_, stats) in ((colour, in_colour), (grey, in_grey))]
    assert len(regions[0]) == len(regions[1])
    for o in objects:  # every node lies in a region (its stripes may make several)
        cx, cy = o["center"]
        for stats in regions:
            assert any(x <= cx <= x + w and y - 30 <= cy <= y + h + 30 for x, y, w, h, _ in stats)


def test_without_ipp_switches_ipp_off_and_back():
    was = cv2.ipp.useIPP()
    with without_ipp():
        assert not cv2.ipp.useIPP()
    assert cv2.ipp.useIPP() == was


def test_a_frame_with_nothing_brighter_than_its_noise_has_no_regions():
    rng = np.random.default_rng(2)
    flat = np.clip(rng.normal(60, 3, (480, 640)), 0, 255).astype(np.uint8)
    coarse, regions = coarse_regions(LazyGray(flat), 18.0, 0.15, 5)
    assert regions is None and coarse.peak < 18.0
    flat[200:240, 300:340] = 200  # one bright square: one region, where it is
    coarse, regions = coarse_regions(LazyGray(flat), 18.0, 0.15, 5)
    labels, stats = regions
    assert len(stats) == 2 and tuple(stats[1, :4] * coarse.scale) == (300, 200, 40, 40)
