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


def _crops(monkeypatch) -> list:
    # Whether each save_figure took the crop of its drawing (True) or matplotlib's own (False).
    taken, crop = [], plots._write_cropped_png
    monkeypatch.setattr(plots, "_write_cropped_png", lambda *a: taken.append(crop(*a)) or taken[-1])
    return taken


@pytest.mark.slow
def test_a_figure_whose_labels_leave_the_canvas_is_saved_as_matplotlib_saves_it(tmp_path, monkeypatch):
    expected_png, expected_svg = _matplotlib_tight(_lobe_like_figure, tmp_path)
    taken = _crops(monkeypatch)
    png, svg = plots.save_figure(_lobe_like_figure(), tmp_path / "ours")
    assert taken == [False]  # the canvas lacks the labels: matplotlib's crop of one more drawing
    ours = np.asarray(Image.open(png))
    assert ours.shape == expected_png.shape
    assert np.array_equal(ours, expected_png)
    _same_svg_page(svg.read_text(), expected_svg)
    assert Image.open(png).info["dpi"] == pytest.approx((150, 150), abs=0.1)


@pytest.mark.slow
def test_a_cropped_drawing_keeps_matplotlibs_page_and_content(tmp_path, monkeypatch):
    expected_png, expected_svg = _matplotlib_tight(_constrained_figure, tmp_path)
    taken = _crops(monkeypatch)
    png, svg = plots.save_figure(_constrained_figure(), tmp_path / "ours")
    assert taken == [True]  # everything on the canvas: the PNG is the drawing, cropped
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


@pytest.mark.slow
@pytest.mark.parametrize("rc", [{"figure.autolayout": True}, {"figure.constrained_layout.use": True},
                                {"savefig.transparent": True}, {"savefig.facecolor": "yellow"}])
def test_the_rcparams_that_change_the_saved_page_are_honoured(tmp_path, monkeypatch, rc):
    """A matplotlibrc asking for a layout engine does not lay the figure out again after its box
    was measured (a constrained figure with colour bars then fails to save); one that paints the
    page (transparent, a face colour) gets matplotlib's own page, not a crop of the canvas."""
    with matplotlib.rc_context(rc):
        expected_png, _ = _matplotlib_tight(_constrained_figure, tmp_path)
        taken = _crops(monkeypatch)
        png, svg = plots.save_figure(_constrained_figure(), tmp_path / "ours")
    ours = np.asarray(Image.open(png))
    assert taken == [not any(k.startswith("savefig.") for k in rc)]
    assert abs(ours.shape[0] - expected_png.shape[0]) <= 1 and abs(ours.shape[1] - expected_png.shape[1]) <= 1
    if "savefig.transparent" in rc:
        assert ours[0, 0, 3] == 0  # the page's corner is transparent, as matplotlib writes it
    if "savefig.facecolor" in rc:
        assert tuple(ours[0, 0, :3]) == (255, 255, 0)
    assert svg.read_text().lstrip().startswith("<?xml")
