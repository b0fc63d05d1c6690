import os
import sys
from pathlib import Path

import pytest
import torch

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))
os.environ.setdefault("MPLBACKEND", "Agg")
torch.set_num_threads(1)

from f2c_core.views import ViewSpec  # noqa: E402

BIPEDAL_LIKE = [
    ViewSpec("angles", "real", size=5),
    ViewSpec("angular_speeds", "real", size=5),
    ViewSpec("hull_velocity", "real", size=2),
    ViewSpec("contacts", "binary", size=2),
    ViewSpec("lidar", "real", size=10),
]


@pytest.fixture
def bipedal_views():
    return list(BIPEDAL_LIKE)


def random_batch(model, H=4, B=6, seed=0, p_missing=0.0):
    """A random raw batch for `model` (binary views get {0, 1} entries)."""
    g = torch.Generator().manual_seed(seed)
    vec, images = model.pack_views({}, (H, B))
    if vec.numel():
        vec.normal_(generator=g)
        for i, v in enumerate(model.vector_views):
            if v.kind == "binary":
                vec[..., i, : v.size] = (vec[..., i, : v.size] > 0).float()
            vec[..., i, v.size:] = 0
    images = [torch.randint(0, 256, im.shape, generator=g, dtype=torch.uint8) for im in images]
    mask = (torch.rand(H, B, model.n_views, generator=g) >= p_missing).float()
    return {"vec": vec, "images": images, "prev_action": torch.randn(H, B, model.action_dim, generator=g),
            "mask": mask, "target_mask": torch.ones_like(mask)}
