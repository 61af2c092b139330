"""Replay costed `auto`'s round-by-round race (crates/boat-sqp/src/scp/race.rs)
on the starts' histories that `cargo run --release --example starts` prints,
for other drop rules.

    python3 benches/drop_replay.py MARGIN [AFTER] [--settled M,KKT] [--slow W] FILE.jsonl...
    python3 benches/drop_replay.py --oracle FILE.jsonl...

After every iteration, a start in the optimality phase with at least AFTER
(default 3) accepted optimality steps whose reference costs more than
(1 + MARGIN) times the best standing cost (another such start's reference,
or a finished start's plan) stops; with `--settled M,KKT`, so does one
whose reference costs more than (1 + M) times the best and whose relative
KKT residual is at most KKT (the planner's rule is `--settled 0.1,0.03`);
once a start has finished with a verified plan, a start not yet in the
optimality phase stops, and with `--slow W` so does one whose reference
costs more than the cheapest finished plan and whose cost, at the rate it
fell over its last W accepted optimality steps, would not reach that plan
within its share of the iterations (166 of the 500 for every start, where
the planner's shares are 167, 167 and 166, less the round). The planner's
rule is `--slow 3`, with the iterations its budget has left, and only for
starts that have seen no feasible point yet, and not with rate limits;
the replay applies it to every start, with rate limits or free time too,
as it does `--settled`. Prints the iterations over all starts without and
with the drops, the median per problem, and every problem whose best plan
the drops would lose (more than 0.1 % costlier).

Each history entry is `[cost, violation, accepted, optimality phase, KKT]`
(the KKT residual, -1 where it was not measured; histories written before
it was recorded have four entries, and the settled rule never fires on
them). The histories mark the optimality phase by its KKT residual, which
histories written before 9ba3bdf and 011bdd6 lack with rate limits or
free time, and those written before session 12 with backward Euler:
there the replay
sees no optimality phase and drops only by the last rule. The planner
does not use the settled rule with rate limits or free time; the replay
applies it wherever asked. A start
that ends infeasible alone also searches for the closest plan, which
`auto` does once for its result: the replay's "without" count is a little
above auto's.
"""
import json
import statistics
import sys


def standing(start, t, after):
    """The reference's cost and KKT residual (None where not measured)
    after t iterations, once `after` optimality steps were accepted; None
    before."""
    cost, kkt, k = None, None, 0
    for c, _viol, accepted, optimal, *rest in start["hist"][:t]:
        if optimal and accepted:
            cost, k = c, k + 1
            kkt = rest[0] if rest and rest[0] >= 0 else None
    return (cost, kkt) if k >= after else None


def too_slow(start, t, cost, best, w, share=166):
    """Whether a start standing at `cost` after t iterations cannot reach
    `best` at the rate its cost fell over its last w accepted optimality
    steps, in the iterations its share has left."""
    costs = [x[0] for x in start["hist"][:t] if x[2] and x[3]]
    if cost <= best or len(costs) <= w:
        return False
    rate = (costs[-1 - w] - costs[-1]) / w
    return rate <= 0 or (cost - best) / rate > share - t


def replay(problem, margin, after, settled, slow=None):
    starts = problem["starts"]
    n = [s["iters"] for s in starts]
    end = list(n)
    alive = [True] * len(starts)
    for t in range(1, max(n) + 1):
        done = [s["cost"] for i, s in enumerate(starts) if alive[i] and n[i] <= t and s["success"]]
        cur = {}
        for i, s in enumerate(starts):
            if alive[i] and n[i] > t:
                st = standing(s, t, after)
                if st is not None:
                    cur[i] = st
                elif done and not any(x[3] for x in s["hist"][:t]):
                    alive[i], end[i] = False, t
        best = min([c for c, _ in cur.values()] + done, default=None)
        if best is None:
            continue
        for i, (c, kkt) in cur.items():
            behind = c > (1 + margin) * best
            calm = settled is not None and kkt is not None and kkt <= settled[1]
            late = slow is not None and done and too_slow(starts[i], t, c, min(done), slow)
            if behind or (calm and c > (1 + settled[0]) * best) or late:
                alive[i], end[i] = False, t
    kept = [s["cost"] for i, s in enumerate(starts) if s["success"] and end[i] == n[i]]
    full = [s["cost"] for s in starts if s["success"]]
    return sum(n), sum(end), min(full, default=float("nan")), min(kept, default=float("nan"))


def oracle(problems):
    """What no drop rule can beat: the cheapest start alone, and with every
    other start stopped at its first optimality iteration (before it no
    cost of its compares). Prints both medians and maxima."""
    alone, floor = [], []
    for p in problems:
        ok = [s for s in p["starts"] if s["success"]]
        if not ok:
            continue
        w = min(ok, key=lambda s: s["cost"])
        first = lambda s: next((i + 1 for i, x in enumerate(s["hist"]) if x[3]), s["iters"])
        alone.append(w["iters"])
        floor.append(w["iters"] + sum(first(s) for s in p["starts"] if s is not w))
    print(f"{len(alone)} problems: the cheapest start alone median {statistics.median(alone)}, "
          f"max {max(alone)}; with the others stopped at their first optimality iteration "
          f"median {statistics.median(floor)}, max {max(floor)}")


def main():
    args = sys.argv[1:]
    if args and args[0] == "--oracle":
        oracle([json.loads(line) for f in args[1:] for line in open(f)])
        return
    settled = None
    if "--settled" in args:
        i = args.index("--settled")
        settled = tuple(float(v) for v in args[i + 1].split(","))
        del args[i : i + 2]
    slow = None
    if "--slow" in args:
        i = args.index("--slow")
        slow = int(args[i + 1])
        del args[i : i + 2]
    margin = float(args[0])
    after = int(args[1]) if len(args) > 1 and not args[1].endswith(".jsonl") else 3
    files = [a for a in args[1:] if a.endswith(".jsonl")]
    problems = [json.loads(line) for f in files for line in open(f)]
    old = new = 0
    per, lost = [], []
    for p in problems:
        a, b, c_full, c_kept = replay(p, margin, after, settled, slow)
        old, new = old + a, new + b
        per.append(b)
        if not c_kept <= c_full * (1 + 1e-3):
            lost.append(f"{p['name']} {c_full:.4f} -> {c_kept:.4f}")
    per.sort()
    rule = f", settled {settled[0]} at KKT <= {settled[1]}" if settled else ""
    rule += f", slow over {slow} steps" if slow is not None else ""
    print(f"margin {margin}, after {after}{rule}: {len(problems)} problems, "
          f"iterations {old} -> {new}, median {per[len(per) // 2]}, max {per[-1]}, "
          f"over 100 {sum(v > 100 for v in per)}, lost {len(lost)}")
    for line in lost:
        print("  lost:", line)


if __name__ == "__main__":
    main()
