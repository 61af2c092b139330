"""Replay costed `auto`'s lock-step race (crates/boat-sqp/src/scp/race.rs)
on the starts' histories that `cargo run --release --example starts` prints,
for other drop margins.

    python3 benches/drop_replay.py MARGIN [AFTER] FILE.jsonl...

After every iteration, a start in the optimality phase with at least AFTER
(default 3) accepted optimality steps whose reference costs more than
(1 + MARGIN) times the best standing cost (another such start's reference,
or a finished start's plan) stops; and once a start has finished with a
verified plan, a start not yet in the optimality phase stops. Prints the
iterations over all starts without and with the drops, the median per
problem, and every problem whose best plan the drops would lose (more
than 0.1 % costlier).

The histories mark the optimality phase by its KKT residual, which is not
defined with rate limits, free time or backward Euler: there the replay
sees no optimality phase and drops only by the second rule. A start that
ends infeasible alone also searches for the closest plan, which `auto`
does once for its result: the replay's "without" count is a little above
auto's.
"""
import json
import sys


def standing(start, t, after):
    """The reference's cost after t iterations, once `after` optimality
    steps were accepted; None before."""
    cost, k = None, 0
    for c, _viol, accepted, optimal in start["hist"][:t]:
        if optimal and accepted:
            cost, k = c, k + 1
    return cost if k >= after else None


def replay(problem, margin, after):
    starts = problem["starts"]
    n = [s["iters"] for s in starts]
    end = list(n)
    alive = [True] * len(starts)
    for t in range(1, max(n) + 1):
        done = [s["cost"] for i, s in enumerate(starts) if alive[i] and n[i] <= t and s["success"]]
        cur = {}
        for i, s in enumerate(starts):
            if alive[i] and n[i] > t:
                c = standing(s, t, after)
                if c is not None:
                    cur[i] = c
                elif done and not any(x[3] for x in s["hist"][:t]):
                    alive[i], end[i] = False, t
        best = min(list(cur.values()) + done, default=None)
        if best is None:
            continue
        for i, c in cur.items():
            if c > (1 + margin) * best:
                alive[i], end[i] = False, t
    kept = [s["cost"] for i, s in enumerate(starts) if s["success"] and end[i] == n[i]]
    full = [s["cost"] for s in starts if s["success"]]
    return sum(n), sum(end), min(full, default=float("nan")), min(kept, default=float("nan"))


def main():
    margin = float(sys.argv[1])
    after = int(sys.argv[2]) if len(sys.argv) > 2 and not sys.argv[2].endswith(".jsonl") else 3
    files = [a for a in sys.argv[2:] if a.endswith(".jsonl")]
    problems = [json.loads(line) for f in files for line in open(f)]
    old = new = 0
    per, lost = [], []
    for p in problems:
        a, b, c_full, c_kept = replay(p, margin, after)
        old, new = old + a, new + b
        per.append(b)
        if not c_kept <= c_full * (1 + 1e-3):
            lost.append(f"{p['name']} {c_full:.4f} -> {c_kept:.4f}")
    per.sort()
    print(f"margin {margin}, after {after}: {len(problems)} problems, iterations {old} -> {new}, "
          f"median {per[len(per) // 2]}, lost {len(lost)}")
    for line in lost:
        print("  lost:", line)


if __name__ == "__main__":
    main()
