"""Compares two primitive libraries of the same catalogue (two characterization campaigns):
per maneuver the duration T_p, per trim the measured forward speed u.

    tests/.venv/bin/python tests/compare_libraries.py A.toml B.toml

Prints the mean of T_p(B) - T_p(A), the median of |T_p(B) - T_p(A)| (absolute and relative to
T_p(A)) over the maneuvers both have, the total T_p of each, and the median |u(B) - u(A)|
over the trims both have."""
import statistics
import sys
import tomllib


def main(a_path, b_path):
    a = tomllib.load(open(a_path, "rb"))
    b = tomllib.load(open(b_path, "rb"))
    ma = {m["id"]: m["duration"] for m in a["maneuver"]}
    mb = {m["id"]: m["duration"] for m in b["maneuver"]}
    both = sorted(ma.keys() & mb.keys())
    if not both:
        sys.exit(f"{a_path} and {b_path} have no maneuver id in common")
    dt = [mb[i] - ma[i] for i in both]
    rel = [abs(mb[i] - ma[i]) / ma[i] for i in both if ma[i] > 0]
    print(f"maneuvers in both: {len(both)}; mean dT {statistics.mean(dt):+.3f} s; "
          f"median |dT| {statistics.median(abs(x) for x in dt):.3f} s "
          f"({statistics.median(rel) * 100:.0f} % of T)")
    print(f"sum of T: {sum(ma[i] for i in both):.1f} s / {sum(mb[i] for i in both):.1f} s")
    ta = {t["id"]: t["u"] for t in a["trim"]}
    tb = {t["id"]: t["u"] for t in b["trim"]}
    trims = sorted(ta.keys() & tb.keys())
    if trims:
        print(f"trims in both: {len(trims)}; median |du| "
              f"{statistics.median(abs(tb[i] - ta[i]) for i in trims):.3f} m/s")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
