"""The dataset heat maps (XIRL paper, Fig. 2): written from states.npy, refused without."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

from xirl_cli.main import app
from xirl_core.config import CollectConfig
from xirl_core.data import collect_dataset
from xirl_core.data.codec import write_png
from xirl_core.data.dataset import list_videos
from xirl_core.errors import DatasetError
from xirl_core.viz.dataset_plots import heatmap_figure, occupancy, plot_dataset_heatmaps


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    cfg = CollectConfig(
        embodiments="gripper,longstick",
        num_demos=3,
        out=tmp_path_factory.mktemp("viz") / "ds",
        image_size=32,
        policy="random",
        max_steps=8,
    )
    collect_dataset(cfg)
    return cfg.out


def test_heat_map_png_is_written(dataset, tmp_path):
    out = plot_dataset_heatmaps(dataset, tmp_path / "fig" / "heat.png", bins=16)
    image = cv2.imread(str(out))
    assert image is not None and image.shape[0] > 300 and image.shape[1] > 600
    assert image.std() > 10  # not blank


def test_heat_maps_have_log_colour_bars_and_the_marks_a_legend(dataset):
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    by_emb: dict = {}
    for record in list_videos(dataset):
        by_emb.setdefault(record.embodiment, []).append(record)
    fig = heatmap_figure(by_emb, bins=16, sample=0)
    try:
        heat = [ax for ax in fig.axes if ax.get_images()]
        assert len(heat) == 2 * len(by_emb)  # agent and debris per embodiment
        for ax in heat:
            (image,) = ax.get_images()
            assert isinstance(image.norm, LogNorm) and image.colorbar is not None
            assert "log scale" in image.colorbar.ax.get_ylabel()
        fig.canvas.draw()
        ticks = [t.get_text() for t in heat[0].get_images()[0].colorbar.ax.get_yticklabels()]
        assert "1" in ticks  # plain counts, not 10^0
        (legend,) = fig.legends
        texts = [t.get_text() for t in legend.get_texts()]
        assert texts == ["goal zone's lower edge", "agent's path", "debris at the start",
                         "debris at the end"]  # fmt: skip
    finally:
        plt.close(fig)


def test_occupancy_puts_y_up_and_x_right():
    counts = occupancy(np.array([[1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]]), bins=2)
    # rows are y (row 0 = bottom, drawn with origin="lower"), columns are x
    assert counts.tolist() == [[1.0, 1.0], [0.0, 1.0]]


def test_dataset_without_states_is_refused(tmp_path):
    folder = tmp_path / "orig" / "train" / "gripper" / "0"
    folder.mkdir(parents=True)
    write_png(folder / "0.png", np.zeros((16, 16, 3), np.uint8))
    with pytest.raises(DatasetError, match="no states.npy"):
        plot_dataset_heatmaps(tmp_path / "orig", tmp_path / "heat.png")


def test_cli_writes_the_figure(dataset, tmp_path):
    out = tmp_path / "heat.png"
    result = CliRunner().invoke(app, ["visualize", "dataset", str(dataset), "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert out.is_file() and str(out) in result.stdout


def test_a_sample_past_the_last_demo_is_refused(dataset, tmp_path):
    with pytest.raises(DatasetError, match=r"sample 9999 is past the last demo with states \("):
        plot_dataset_heatmaps(dataset, tmp_path / "heat.png", sample=9999)
    assert not (tmp_path / "heat.png").exists()


@pytest.mark.parametrize(
    "args", [["/no/such/dataset"], ["{ds}", "--split", "test"], ["{ds}", "--sample", "9999"]]
)
def test_cli_bad_dataset_is_one_line(dataset, tmp_path, args):
    args = [a.replace("{ds}", str(dataset)) for a in args]
    result = CliRunner().invoke(app, ["visualize", "dataset", *args, "-o", str(tmp_path / "h.png")])
    assert result.exit_code == 1
    assert result.stderr.startswith("error: ") and result.stderr.count("\n") == 1
    assert "Traceback" not in result.output
