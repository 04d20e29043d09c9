"""plots.save_figure: one drawing per format, yet the same files as matplotlib's
``savefig(bbox_inches="tight")`` at 150 dpi (the PNG pixel for pixel where matplotlib's own
crop is what save_figure does; the same page size otherwise), nothing of the figure cut off."""

import re

import matplotlib
import numpy as np
import pytest

from phongvsphys import plots

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from PIL import Image  # noqa: E402


def _lobe_like_figure():
    # A four-panel semilog figure like plot_fit_lobes': its x labels hang below the canvas.
    fig, axes = plt.subplots(1, 4, figsize=(12.0, 3.0), squeeze=False)
    rng = np.random.default_rng(1)
    for k, ax in enumerate(axes[0]):
        ax.semilogy(np.linspace(-90, 90, 181), rng.random(181) + 0.01, label="curve")
        ax.set_xlabel("theta_o [deg], + on the mirror side")
        ax.set_title(f"panel {k}", fontsize=9)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("a title", fontsize=9)
    return fig


def _constrained_figure():
    # Everything inside the canvas (constrained layout): the PNG is a crop of the one drawing.
    fig, axes = plt.subplots(2, 3, figsize=(7.5, 4.0), squeeze=False, layout="constrained")
    rng = np.random.default_rng(2)
    for ax in axes.ravel():
        image = ax.imshow(rng.random((10, 20)), aspect="auto")
        fig.colorbar(image, ax=ax)
        ax.set_title("a panel", fontsize=6)
    fig.suptitle("a constrained figure")
    return fig


def _matplotlib_tight(make, tmp_path):
    fig = make()
    fig.savefig(tmp_path / "mpl.png", dpi=150, bbox_inches="tight")
    fig.savefig(tmp_path / "mpl.svg", bbox_inches="tight")
    plt.close(fig)
    return np.asarray(Image.open(tmp_path / "mpl.png")), (tmp_path / "mpl.svg").read_text()


def _svg_size(text):
    found = re.search(r'width="([0-9.]+)pt" height="([0-9.]+)pt"', text)
    return float(found.group(1)), float(found.group(2))


def _same_svg_page(ours, theirs):
    # The SVG's page is the box measured on the Agg drawing, matplotlib's on an SVG renderer
    # (text metrics at 72 dpi, not 150): about a point apart on a page of 700. Never smaller
    # (nothing cut off), and within 0.5%.
    for mine, expected in zip(_svg_size(ours), _svg_size(theirs)):
        assert expected - 0.5 <= mine <= expected * 1.005


@pytest.mark.slow
def test_a_figure_whose_labels_leave_the_canvas_is_saved_as_matplotlib_saves_it(tmp_path):
    expected_png, expected_svg = _matplotlib_tight(_lobe_like_figure, tmp_path)
    png, svg = plots.save_figure(_lobe_like_figure(), tmp_path / "ours")
    ours = np.asarray(Image.open(png))
    assert ours.shape == expected_png.shape
    assert np.array_equal(ours, expected_png)
    _same_svg_page(svg.read_text(), expected_svg)
    assert Image.open(png).info["dpi"] == pytest.approx((150, 150), abs=0.1)


@pytest.mark.slow
def test_a_cropped_drawing_keeps_matplotlibs_page_and_content(tmp_path):
    expected_png, expected_svg = _matplotlib_tight(_constrained_figure, tmp_path)
    png, svg = plots.save_figure(_constrained_figure(), tmp_path / "ours")
    ours = np.asarray(Image.open(png))
    # The crop rounds the padded box to whole pixels where matplotlib truncates: one pixel at most.
    assert abs(ours.shape[0] - expected_png.shape[0]) <= 1 and abs(ours.shape[1] - expected_png.shape[1]) <= 1

    def inked(image):  # the bounding box of every non-white pixel
        rows, cols = np.nonzero(np.any(image[..., :3] < 250, axis=-1))
        return np.array([rows.min(), rows.max(), cols.min(), cols.max()])

    assert np.abs(inked(ours) - inked(expected_png)).max() <= 1
    # And the same amount of ink: no panel, colour bar or title lost or doubled.
    ink = lambda image: float(np.mean(255 - image[..., :3].astype(float)))  # noqa: E731
    assert ink(ours) == pytest.approx(ink(expected_png), rel=0.02)
    _same_svg_page(svg.read_text(), expected_svg)
