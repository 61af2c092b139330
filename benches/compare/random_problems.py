"""The benchmark's random problems (examples/shared/random.rs, random_scenario)
in Python, draw for draw: the same xorshift64* generator and the same order
of draws, so `random_scenarios(30, 20261212)` are the 30 random problems of
`cargo run --release --example benchmark -- 30 20261212` (the scenario dicts,
as random.rs writes them as JSON text). compare.py `--random COUNT:SEED`
solves those whose current compare.py's model states (not "river").
"""
from __future__ import annotations

from typing import Any, Dict, List

MASK = (1 << 64) - 1


class Rng:
    """xorshift64*, as random.rs's Rng."""

    def __init__(self, seed: int) -> None:
        self.s = seed & MASK

    def next(self) -> float:
        s = self.s
        s ^= s >> 12
        s ^= (s << 25) & MASK
        s ^= s >> 27
        self.s = s
        return (((s * 0x2545_F491_4F6C_DD1D) & MASK) >> 11) / float(1 << 53)

    def range(self, a: float, b: float) -> float:
        return a + (b - a) * self.next()


def _circles(rng: Rng, start, goal) -> List[Dict[str, Any]]:
    # random.rs Circles { most: 5, tries: 100, along: (0, 1), spread: 15,
    # radius: (2, 8), keep: 8 }
    most, tries_max, along, spread, radius, keep = 5.0, 100, (0.0, 1.0), 15.0, (2.0, 8.0), 8.0
    obstacles: List[Dict[str, Any]] = []
    count = int(rng.next() * most)
    tries = 0
    while len(obstacles) < count and tries < tries_max:
        tries += 1
        s = rng.range(*along)
        cx = start[0] + s * (goal[0] - start[0]) + rng.range(-spread, spread)
        cy = start[1] + s * (goal[1] - start[1]) + rng.range(-spread, spread)
        r = rng.range(*radius)

        def clear(p) -> bool:
            return ((p[0] - cx) ** 2 + (p[1] - cy) ** 2) ** 0.5 > r + keep

        if clear(start) and clear(goal):
            obstacles.append({"shape": "circle", "center": [cx, cy], "radius": r})
    return obstacles


def random_scenario(rng: Rng, i: int) -> Dict[str, Any]:
    start = [rng.range(-60.0, 60.0), rng.range(-60.0, 60.0)]
    goal = [rng.range(-60.0, 60.0), rng.range(-60.0, 60.0)]
    while ((goal[0] - start[0]) ** 2 + (goal[1] - start[1]) ** 2) ** 0.5 < 30.0:
        goal = [rng.range(-60.0, 60.0), rng.range(-60.0, 60.0)]
    kind = int(rng.next() * 5.0)
    if kind == 0:
        current: Dict[str, Any] = {"kind": "none"}
    elif kind == 1:
        vx = rng.range(-0.6, 0.6)
        vy = rng.range(-0.6, 0.6)
        current = {"kind": "uniform", "vx": vx, "vy": vy}
    elif kind == 2:
        current = {"kind": "whirlpool", "scale": rng.range(0.2, 0.8)}
    elif kind == 3:
        current = {"kind": "vortex", "scale": rng.range(0.2, 0.8)}
    else:
        vmax = rng.range(0.2, 0.8)
        angle = rng.range(-3.1, 3.1)
        current = {"kind": "river", "vmax": vmax, "half_width": 150, "angle": angle}
    obstacles = _circles(rng, start, goal)
    costs = [{}, {"fuel": 0.0001}, {"distance": 1.0}][min(int(rng.next() * 3.0), 2)]
    heading = rng.range(-3.1, 3.1)
    return {
        "name": f"random_{i}", "current": current,
        "start": [start[0], start[1], heading, 0, 0, 0],
        "goal": [goal[0], goal[1], None, 0, 0, 0],
        "goal_tolerance": [0, 0, 0, 0.1, 0.1, 0.1],
        "horizon": {"steps": 150, "dt": 0.5},
        "obstacles": obstacles, "costs": costs,
    }


def random_scenarios(count: int, seed: int) -> List[Dict[str, Any]]:
    rng = Rng(max(seed, 1))
    return [random_scenario(rng, i) for i in range(count)]
