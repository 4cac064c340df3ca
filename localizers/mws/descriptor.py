"""The ``"mws"`` descriptor: one trained MWS-Net branch maps a scan to a feature map.

Registered in :mod:`localizers.descriptors.catalog` on first use (``get_descriptor("mws")``),
so that importing :mod:`localizers` never imports torch. The descriptor of a
scan is the U-Net's output feature map, average-pooled by
``config.descriptor_pool`` and flattened; like the other descriptors it is
compared by NCC (METHOD.md eq. 3).

Examples
--------
>>> import numpy as np
>>> from localizers.descriptors.catalog import get_descriptor
>>> d = get_descriptor("mws")
>>> scans = np.random.default_rng(0).normal(size=(3, 11, 369)).astype(np.float32)
>>> d.extract(scans).shape == (3, d.config.descriptor_dim)
True
"""

from __future__ import annotations

import functools
import os
from collections.abc import Hashable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from lgpr_common import ConfigError
from localizers.descriptors.catalog import Descriptor, register_descriptor
from localizers.mws.config import MWSNetConfig
from localizers.mws.weights import DEFAULT_WEIGHTS, build_network, load_weights


@functools.lru_cache(maxsize=4)
def _cached_network(path: str, mtime_ns: int, size: int, device: str) -> tuple[Any, MWSNetConfig]:
    import torch

    weights = load_weights(path)
    net = build_network(weights).to(device, memory_format=torch.channels_last)
    return net, weights.config


def _device(name: str) -> str:
    import torch

    if name == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    return name


@register_descriptor
@dataclass(frozen=True)
class MWSDescriptor(Descriptor):
    """MWS-Net features of a scan (Zhang et al., ICRA 2024; METHOD.md 2).

    Parameters
    ----------
    weights : str | None
        Weights file; ``None`` loads the shipped ``weights/mws_default.pt``.
    batch_size : int
        Scans per forward pass.
    device : str
        ``"cpu"`` (default), ``"cuda"`` or ``"auto"``.

    Raises
    ------
    FileNotFoundError, localizers.mws.weights.WeightsError
        When the weights cannot be read or do not fit (on construction).
    ValueError
        In :meth:`extract`, for scans of another shape than the network was trained on.
    """

    name: ClassVar[str] = "mws"
    weights: str | None = None
    batch_size: int = 1024
    device: str = "cpu"

    def __post_init__(self) -> None:
        if isinstance(self.batch_size, bool) or not isinstance(self.batch_size, int):
            raise ConfigError(f"batch_size must be an int >= 1, got {self.batch_size!r}")
        if self.batch_size < 1:
            raise ConfigError(f"batch_size must be an int >= 1, got {self.batch_size!r}")
        if self.device not in ("auto", "cpu", "cuda"):
            raise ConfigError(f"device must be 'auto', 'cpu' or 'cuda', got {self.device!r}")
        self._network()  # fail now, not at the first scan, on bad weights

    @property
    def weights_path(self) -> Path:
        """The weights file used."""
        return Path(self.weights) if self.weights is not None else DEFAULT_WEIGHTS

    @property
    def config(self) -> MWSNetConfig:
        """Architecture of the loaded network."""
        return self._network()[1]

    def _network(self) -> tuple[Any, MWSNetConfig]:
        path = self.weights_path
        if not path.is_file():
            raise FileNotFoundError(f"MWS-Net weights file {path} does not exist")
        st = os.stat(path)
        return _cached_network(
            str(path.resolve()), st.st_mtime_ns, st.st_size, _device(self.device)
        )

    def identity(self) -> Hashable:
        """The parameters and the weights file's resolved path, mtime and size."""
        path = self.weights_path
        st = os.stat(path)
        return (self, str(path.resolve()), st.st_mtime_ns, st.st_size)

    def dim(self, scan_shape: tuple[int, int]) -> int:
        """Descriptor length (fixed by the network; ``scan_shape`` must be the trained one)."""
        self._check_shape(tuple(scan_shape))
        return self.config.descriptor_dim

    def _check_shape(self, shape: tuple[int, ...]) -> None:
        if shape != self.config.scan_shape:
            raise ConfigError(
                f"mws was trained on scans of shape {self.config.scan_shape} "
                f"(channels, samples), got {shape} ({self.weights_path})"
            )

    def _extract(self, scans: NDArray[np.float32]) -> NDArray[np.float32]:
        import torch

        from localizers.mws.network import scan_images

        self._check_shape(scans.shape[1:])
        net, config = self._network()
        device = next(net.parameters()).device
        out = np.empty((len(scans), config.descriptor_dim), np.float32)
        with torch.inference_mode():
            for i in range(0, len(scans), self.batch_size):
                images = torch.from_numpy(scan_images(scans[i : i + self.batch_size], config))
                feats = net.describe(images.to(device))
                out[i : i + len(images)] = feats.cpu().numpy()
        return out
