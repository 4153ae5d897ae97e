"""Lane proposals (SD-baseline guesses, lanes traced in the dense maps) as the decoder's fixed-size slots.

    proposal_slots(points_m [N, P, 3], confidence [N], topology [N, N], k, P) →
        proposals [k, P, 3] (normalised; 0.5 where empty), proposal_mask [k], proposal_conf [k],
        proposal_topology [k, k]

The ``k`` most confident lanes (stable on ties) fill the first slots; the rest stay empty (free queries).
"""

from __future__ import annotations

import numpy as np
import torch

from .contracts import ProposalSlots
from .point_norm import normalise_points


def proposal_slots(
    points_m: np.ndarray, confidence: np.ndarray, topology: np.ndarray, k: int, num_points: int = 11
) -> ProposalSlots:
    proposals = torch.full((k, num_points, 3), 0.5)
    mask = torch.zeros(k, dtype=torch.bool)
    conf = torch.zeros(k)
    topo = torch.zeros(k, k)
    order = np.argsort(-np.asarray(confidence), kind="stable")[:k]
    n = len(order)
    if n:
        proposals[:n] = normalise_points(torch.from_numpy(np.asarray(points_m[order], np.float32)))
        mask[:n] = True
        conf[:n] = torch.from_numpy(np.asarray(confidence[order], np.float32))
        topo[:n, :n] = torch.from_numpy(np.asarray(topology[np.ix_(order, order)], np.float32))
    return {"proposals": proposals, "proposal_mask": mask, "proposal_conf": conf, "proposal_topology": topo}
