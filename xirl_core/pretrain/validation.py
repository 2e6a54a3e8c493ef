"""What pretraining measures on the valid split while it trains.

Two figures per embodiment, the held-out one included (it is the one that matters):

- ``valid/loss/{emb}``: the algorithm's loss on fixed, un-augmented batches of that
  embodiment's valid videos (``valid/loss``: batches mixing the training embodiments,
  the figure the loss is optimised on);
- ``valid/tau/{emb}`` (Kendall's tau, stride 3, among that embodiment's valid videos)
  and ``valid/tau_cross/{emb}`` (its videos against every other embodiment's): does
  the embedding order frames by task progress, within a body and across bodies?

And two that say whether the run learns at all (``xirl_core.pretrain.learning_check``):
``valid/trivial_loss``, the loss of the ``valid/loss`` batches for an embedding that
tells no frame from another (where ``Algorithm.trivial_loss`` has one), and
``valid/spread``, how far the embedded valid videos move around their mean, as a share
of their norm.

The batches and the videos are fixed at the start (the first ``eval_videos`` of each
embodiment, in dataset order), so figures are comparable from one evaluation to the
next and across resumes. The encoder (and the algorithm's own modules) are in eval
mode and nothing is augmented. An algorithm that does not train has no loss: only its
tau figures are measured.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from xirl_core.algos.base import Algorithm, VideoBatch
from xirl_core.config.pretrain import PretrainConfig
from xirl_core.data.dataset import list_embodiments, list_splits
from xirl_core.data.frame_cache import FrameCache
from xirl_core.data.samplers import FrameSampler
from xirl_core.evaluation.alignment import kendall_tau
from xirl_core.preprocess import frames_to_tensor
from xirl_core.pretrain.batches import fixed_batches
from xirl_core.pretrain.learning_check import embedding_spread

EMBED_CHUNK = 256  # frames per forward pass when embedding whole videos


class Validator:
    """Fixed valid batches and videos of every embodiment, and the figures on them."""

    def __init__(
        self,
        config: PretrainConfig,
        training: list[str],
        sampler: FrameSampler,
        device: torch.device,
        second_view: bool = False,
    ) -> None:
        self.training = training
        self.device = device
        self.mixed: list[VideoBatch] = []
        self.per_embodiment: dict[str, list[VideoBatch]] = {}
        self.videos: dict[str, list[np.ndarray]] = {}
        cfg, train = config.data, config.train
        if "valid" not in list_splits(cfg.root) or (
            train.eval_batches == 0 and train.eval_videos == 0
        ):
            return
        present = list_embodiments(cfg.root, "valid")
        cache = FrameCache.load(
            cfg.root,
            "valid",
            present,
            cfg.image_size,
            cfg.frame_cache_dir,
            workers=cfg.load_workers,
        )

        def batches(indices: list[int]) -> list[VideoBatch]:
            if len(indices) < 2 or train.eval_batches == 0:
                return []
            sub = FrameCache(
                videos=tuple(cache[i] for i in indices),
                size=cache.size,
                split=cache.split,
                embodiments=tuple(dict.fromkeys(cache[i].embodiment for i in indices)),
            )
            return fixed_batches(
                sub,
                sampler,
                cfg.videos_per_batch,
                cfg.frames_per_video,
                train.eval_batches,
                train.seed,
                device,
                second_view,
            )

        by_embodiment = {e: [i for i, v in enumerate(cache) if v.embodiment == e] for e in present}
        self.mixed = batches([i for e in training if e in present for i in by_embodiment[e]])
        for emb, indices in by_embodiment.items():
            self.per_embodiment[emb] = batches(indices)
            if train.eval_videos:
                self.videos[emb] = [cache[i].frames for i in indices[: train.eval_videos]]

    @property
    def active(self) -> bool:
        return bool(self.mixed or any(self.per_embodiment.values()) or self.videos)

    @torch.no_grad()
    def evaluate(self, algo: Algorithm, encoder: nn.Module) -> dict[str, float]:
        """The figures, with ``encoder`` and the algorithm's modules in eval mode (the
        caller restores their modes)."""
        encoder.eval()
        algo.modules.eval()
        out: dict[str, float] = {}
        if self.mixed and algo.trains:
            out["valid/loss"] = _mean_loss(algo, encoder, self.mixed)
            trivial = [algo.trivial_loss(b, encoder.embedding_dim) for b in self.mixed]
            if all(t is not None for t in trivial):
                out["valid/trivial_loss"] = float(np.mean([t.item() for t in trivial]))
        for emb, batches in self.per_embodiment.items():
            if batches and algo.trains:
                out[f"valid/loss/{emb}"] = _mean_loss(algo, encoder, batches)
        embs = {e: [self._embed(encoder, v) for v in vids] for e, vids in self.videos.items()}
        if any(embs.values()):
            out["valid/spread"] = embedding_spread([x for vids in embs.values() for x in vids])
        for emb, own in embs.items():
            if len(own) >= 2:
                out[f"valid/tau/{emb}"] = kendall_tau(own)[0]
            others = [x for e, vids in embs.items() if e != emb for x in vids]
            if own and others:
                out[f"valid/tau_cross/{emb}"] = kendall_tau(own, others)[0]
        return out

    def _embed(self, encoder: nn.Module, frames: np.ndarray) -> np.ndarray:
        chunks = [
            encoder(frames_to_tensor(torch.from_numpy(np.array(part))).to(self.device))
            for part in (frames[i : i + EMBED_CHUNK] for i in range(0, len(frames), EMBED_CHUNK))
        ]
        return torch.cat(chunks).float().cpu().numpy()


def _mean_loss(algo: Algorithm, encoder: nn.Module, batches: list[VideoBatch]) -> float:
    return float(np.mean([algo.compute_loss(encoder, b)["loss"].item() for b in batches]))
