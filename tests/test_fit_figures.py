"""fit --all's figures drawn in worker processes (phongvsphys.fitting.figures): a figure drawn
there is the file the plot function writes, and a figure that fails raises in the parent."""

import numpy as np
import pytest

from phongvsphys.fitting.figures import FigureWorkers


@pytest.mark.slow
def test_worker_draws_the_figure_and_reports_a_failure(tmp_path):
    with FigureWorkers(1) as figures:
        figures.draw("plot_loss_curves", {"run": np.linspace(1.0, 0.1, 20)}, tmp_path / "loss", "a title")
        figures.wait()
    assert (tmp_path / "loss.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (tmp_path / "loss.svg").read_text().lstrip().startswith("<?xml")
    with pytest.raises(AttributeError):
        with FigureWorkers(1) as figures:
            figures.draw("plot_that_does_not_exist", tmp_path / "never")
            figures.wait()
    assert not list(tmp_path.glob("never*"))


@pytest.mark.slow
def test_no_workers_draws_here(tmp_path):
    with FigureWorkers(0) as figures:
        figures.draw("plot_loss_curves", {"run": np.linspace(1.0, 0.1, 5)}, tmp_path / "loss")
        assert (tmp_path / "loss.png").exists()  # at once, before any wait
