"""A procedural road network: a jittered street grid with removed links (T intersections), curved
streets and diagonals, each street with its lanes per direction, one-way streets, bike lanes and
left-turn pockets. Coordinates are metres in the world's city frame (SIM)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass
class Street:
    id: int
    a: int  # node ids
    b: int
    polyline: np.ndarray  # [N, 2] from node a to node b
    lanes_fwd: int  # a → b
    lanes_bwd: int  # b → a (0: one-way)
    major: bool
    bike: bool
    pocket_at_b: bool  # a left-turn pocket on the a → b approach
    pocket_at_a: bool
    name: str

    @property
    def oneway(self) -> bool:
        return self.lanes_bwd == 0


@dataclass
class RoadNetwork:
    nodes: dict[int, np.ndarray]
    streets: list[Street] = field(default_factory=list)

    def streets_at(self, node: int) -> list[Street]:
        return [s for s in self.streets if node in (s.a, s.b)]


def _curve(p0: np.ndarray, p1: np.ndarray, bulge_m: float, n: int = 24) -> np.ndarray:
    t = np.linspace(0, 1, n)[:, None]
    d = p1 - p0
    normal = np.array([-d[1], d[0]]) / max(np.linalg.norm(d), 1e-9)
    return p0 + t * d + normal * bulge_m * np.sin(np.pi * t)


def generate_network(seed: int, size_m: float = 2000.0) -> RoadNetwork:
    rng = np.random.default_rng(seed)
    half = size_m / 2

    def lines() -> list[float]:
        out, v = [], -half + rng.uniform(40, 80)
        while v < half - 40:
            out.append(v)
            v += rng.uniform(90, 170)
        return out

    xs, ys = lines(), lines()
    major_x = {i for i in range(len(xs)) if rng.random() < 0.3}
    major_y = {j for j in range(len(ys)) if rng.random() < 0.3}
    nodes: dict[tuple[int, int], int] = {}
    pos: dict[int, np.ndarray] = {}
    for i, x in enumerate(xs):
        for j, y in enumerate(ys):
            k = len(pos)
            nodes[(i, j)] = k
            pos[k] = np.array([x + rng.normal(0, 4), y + rng.normal(0, 4)])
    net = RoadNetwork(pos)
    names = iter(
        f"{w} {t}"
        for t in ("St", "Ave", "Blvd", "Rd")
        for w in (
            "Oak",
            "Pine",
            "Elm",
            "Cedar",
            "Maple",
            "Lake",
            "Hill",
            "River",
            "Park",
            "Mill",
            "Grove",
            "Ridge",
            "Bay",
            "Sun",
            "Stone",
            "Mesa",
            "Vista",
            "Ash",
            "Birch",
            "Fox",
        )
    )

    def add(a: int, b: int, major: bool, curved: bool, name: str) -> None:
        p0, p1 = pos[a], pos[b]
        poly = _curve(p0, p1, rng.uniform(6, 16) * rng.choice([-1, 1])) if curved else np.stack([p0, p1])
        if major:
            fwd = bwd = int(rng.integers(2, 5))
            oneway = False
        else:
            oneway = rng.random() < 0.2
            fwd = int(rng.integers(1, 3)) if oneway else 1
            bwd = 0 if oneway else 1
        net.streets.append(
            Street(
                len(net.streets),
                a,
                b,
                poly,
                fwd,
                bwd,
                major,
                bool(rng.random() < 0.3),
                bool(major and rng.random() < 0.5),
                bool(major and not oneway and rng.random() < 0.5),
                name,
            )
        )

    for i in range(len(xs)):
        name = next(names, f"Street {i}")
        for j in range(len(ys) - 1):
            if i not in major_x and rng.random() < 0.12:
                continue  # a removed link: T intersections at its ends
            add(nodes[(i, j)], nodes[(i, j + 1)], i in major_x, rng.random() < 0.08, name)
    for j in range(len(ys)):
        name = next(names, f"Avenue {j}")
        for i in range(len(xs) - 1):
            if j not in major_y and rng.random() < 0.12:
                continue
            add(nodes[(i, j)], nodes[(i + 1, j)], j in major_y, rng.random() < 0.08, name)
    # diagonals across a few blocks (corner to corner)
    for _ in range(max(1, len(xs) * len(ys) // 40)):
        i, j = int(rng.integers(0, len(xs) - 1)), int(rng.integers(0, len(ys) - 1))
        a, b = nodes[(i, j)], nodes[(i + 1, j + 1)]
        if not any({s.a, s.b} == {a, b} for s in net.streets):
            add(a, b, False, False, "Diagonal " + str(i))
    # drop isolated nodes
    used = {s.a for s in net.streets} | {s.b for s in net.streets}
    net.nodes = {k: v for k, v in pos.items() if k in used}
    return net


def heading_of(poly: np.ndarray, at_end: bool) -> float:
    d = poly[-1] - poly[-2] if at_end else poly[1] - poly[0]
    return math.atan2(d[1], d[0])
