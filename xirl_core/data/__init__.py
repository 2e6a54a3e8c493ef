"""Datasets of demo videos: generating them (``collect``) and reading them (``dataset``)."""

from xirl_core.data.collect import CollectSummary, DemoEvent, collect_dataset
from xirl_core.data.dataset import (
    VideoRecord,
    list_embodiments,
    list_splits,
    list_videos,
    load_frames,
)
from xirl_core.data.manifest import read_manifest

__all__ = [
    "CollectSummary",
    "DemoEvent",
    "VideoRecord",
    "collect_dataset",
    "list_embodiments",
    "list_splits",
    "list_videos",
    "load_frames",
    "read_manifest",
]
