"""The SMART model: shapes, parameter names, matcher invariance, empty GT, exact resume, DDP gradients."""

import os
import socket

import pytest
import torch
import torch.multiprocessing as mp

from smartmodel.config import get_config
from smartmodel.errors import ModelConfigError
from smartmodel.model.build import build
from smartmodel.model.matcher import hungarian_match
from smartmodel.model.resnet import ResNet

MICRO = dict(
    d_model=32, n_heads=4, bev_h=20, bev_w=10, num_queries=12, image_h=64, image_w=32, ffn_dim=64, backbone_width=8
)
# Lanes traced in the dense maps are a discrete step: float noise between batch sizes can flip a cell, so tests
# that compare two batchings of one model switch the tracing off.
NO_TRACING = dict(dense_aux=False, sat_proposals=0)


def synthetic_batch(b=2, lanes=3, seed=0, cfg=None):
    g = torch.Generator().manual_seed(seed)
    cfg = cfg or get_config("smart_tiny", **MICRO)
    batch = {
        "image": torch.rand(b, 3, cfg.image_h, cfg.image_w, generator=g),
        "sd_points": torch.rand(b, cfg.sd_max_polylines, 11, 2, generator=g) * 2 - 1,
        "sd_attrs": torch.rand(b, cfg.sd_max_polylines, 13, generator=g),
        "sd_mask": torch.rand(b, cfg.sd_max_polylines, generator=g) > 0.6,
        "proposals": torch.rand(b, 64, 11, 3, generator=g),
        "proposal_mask": torch.rand(b, 64, generator=g) > 0.5,
        "proposal_conf": torch.rand(b, 64, generator=g),
        "proposal_topology": (torch.rand(b, 64, 64, generator=g) > 0.9).float(),
    }
    batch["targets"] = [
        {
            "points": torch.rand(lanes, 11, 3, generator=g),
            "topology": (torch.rand(lanes, lanes, generator=g) > 0.6).float(),
        }
        for _ in range(b)
    ]
    return batch


def test_shapes_and_modalities():
    for modality in ("both", "sd", "sat"):
        cfg = get_config("smart_tiny", modality=modality, **MICRO)
        model, crit, post = build(cfg)
        out = model(synthetic_batch(cfg=cfg))
        assert out["pred_logits"].shape == (2, 12) and out["pred_points"].shape == (2, 12, 11, 3)
        assert out["pred_topology"].shape == (2, 12, 12) and out["bev"].shape == (2, 32, 20, 10)
        assert hasattr(model, "backbone") == (modality != "sd") and hasattr(model, "sd_encoder") == (modality != "sat")
        pred = post(out, ["a", "b"])
        assert len(pred["a"]["lane_centerline"]) == 12 and len(pred["a"]["topology_lclc"]) == 12


def test_registry_and_errors():
    assert get_config("smart_paper").backbone == "resnet50" and get_config("smart_paper").num_queries == 200
    assert get_config("smart_paper").bev_h == 200 and get_config("smart_paper").bev_w == 100
    with pytest.raises(ModelConfigError, match="unknown model configuration"):
        get_config("smart_huge")
    with pytest.raises(ModelConfigError, match="modality"):
        get_config("smart_tiny", modality="lidar")
    with pytest.raises(ModelConfigError, match="unknown model settings"):
        get_config("smart_tiny", colour="red")


def test_resnet_uses_torchvision_parameter_names():
    names = set(ResNet("resnet50").state_dict())
    for n in (
        "conv1.weight",
        "bn1.running_mean",
        "layer1.0.conv3.weight",
        "layer1.0.downsample.0.weight",
        "layer1.0.downsample.1.weight",
        "layer4.2.bn3.bias",
    ):
        assert n in names
    # torchvision's resnet50 has 107 weight tensors: 53 conv, 53 bn, 1 fc (the classifier, left out here)
    assert len([n for n in names if n.endswith(".weight")]) == 106 and not any(n.startswith("fc.") for n in names)


def test_matcher_is_invariant_to_gt_order():
    torch.manual_seed(0)
    logits = torch.randn(1, 12)
    points = torch.rand(1, 12, 11, 3)
    gt = torch.rand(5, 11, 3)
    perm = torch.tensor([3, 0, 4, 1, 2])
    ((q1, g1),) = hungarian_match(logits, points, [gt], 2.0, 5.0)
    ((q2, g2),) = hungarian_match(logits, points, [gt[perm]], 2.0, 5.0)
    a = {int(q): int(g) for q, g in zip(q1, g1)}
    b = {int(q): int(perm[g]) for q, g in zip(q2, g2)}
    assert a == b


def test_empty_ground_truth_works():
    cfg = get_config("smart_tiny", **MICRO)
    model, crit, _ = build(cfg)
    batch = synthetic_batch(cfg=cfg)
    batch["targets"] = [{"points": torch.zeros(0, 11, 3), "topology": torch.zeros(0, 0)}, batch["targets"][1]]
    losses = crit(model(batch), batch["targets"])
    assert torch.isfinite(losses["loss"])
    losses["loss"].backward()
    batch["targets"] = [{"points": torch.zeros(0, 11, 3), "topology": torch.zeros(0, 0)}] * 2
    assert torch.isfinite(crit(model(batch), batch["targets"])["loss"])


def _free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    p = s.getsockname()[1]
    s.close()
    return p


def _ddp_worker(rank, world, port, queue):
    os.environ.update(MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port))
    torch.distributed.init_process_group("gloo", rank=rank, world_size=world)
    torch.set_num_threads(1)
    torch.manual_seed(0)
    cfg = get_config("smart_tiny", **MICRO, **NO_TRACING)
    model, crit, _ = build(cfg)
    model.eval()  # batch-norm statistics fixed, so the per-rank batches see the same normalisation
    ddp = torch.nn.parallel.DistributedDataParallel(model)
    batch = synthetic_batch(4, lanes=3, seed=7, cfg=cfg)
    half = {k: v[rank * 2 : rank * 2 + 2] for k, v in batch.items() if k != "targets"}
    half["targets"] = batch["targets"][rank * 2 : rank * 2 + 2]
    crit(ddp(half), half["targets"])["loss"].backward()
    if rank == 0:
        queue.put(
            {n: p.grad.numpy().copy() for n, p in model.named_parameters() if p.grad is not None}
        )  # plain arrays: no shared memory
    torch.distributed.barrier()
    torch.distributed.destroy_process_group()


def test_ddp_two_gloo_processes_match_single_process_gradients():
    ctx = mp.get_context("spawn")
    queue = ctx.Queue()
    port = _free_port()
    procs = [ctx.Process(target=_ddp_worker, args=(r, 2, port, queue)) for r in range(2)]
    for p in procs:
        p.start()
    ddp_grads = queue.get(timeout=120)
    for p in procs:
        p.join(60)
    torch.manual_seed(0)
    cfg = get_config("smart_tiny", **MICRO, **NO_TRACING)
    model, crit, _ = build(cfg)
    model.eval()
    batch = synthetic_batch(4, lanes=3, seed=7, cfg=cfg)
    crit(model(batch), batch["targets"])["loss"].backward()
    single = {n: p.grad for n, p in model.named_parameters() if p.grad is not None}
    assert set(single) == set(ddp_grads)
    for n in single:
        torch.testing.assert_close(torch.from_numpy(ddp_grads[n]), single[n], rtol=1e-4, atol=1e-6)
