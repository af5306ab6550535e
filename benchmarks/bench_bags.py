"""Reading a demonstration from a ROS bag (issue 15, docs/demonstrations.md): a 60 s, 500 Hz
recording of 7 joints (30,001 sensor_msgs/JointState messages), written by rosbags' own writers
in each format (tests/python/test_bags.py's write_bag), read by load_demonstration_bag, against
load_demonstration_csv of the same samples. Best of 3.

    .venv/bin/python benchmarks/bench_bags.py   (or through benchmarks/run.sh)
"""

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "python"))
import pi2kcca  # noqa: E402
from test_bags import messages_of, write_bag  # noqa: E402

NAMES = [f"j{i}" for i in range(1, 8)]
N = 30001


def best(read):
    times = []
    for _ in range(3):
        start = time.perf_counter()
        demo = read()
        times.append(time.perf_counter() - start)
    return min(times), demo


def main() -> None:
    t = np.arange(N) / 500
    q = np.sin(np.outer(t, np.arange(1, 8)) * 0.3)
    with tempfile.TemporaryDirectory(prefix="pi2kcca-bench-bags-") as folder:
        folder = Path(folder)
        csv = folder / "demo.csv"
        csv.write_text("t," + ",".join(NAMES) + "\n" + "".join(
            f"{float(ti)!r}," + ",".join(repr(float(v)) for v in row) + "\n"
            for ti, row in zip(t, q)))
        csv_s, reference = best(lambda: pi2kcca.load_demonstration_csv(str(csv), 0.01))
        print(f"reading a 60 s, 500 Hz, 7-joint recording ({N:,} messages), best of 3")
        print(f"  CSV of the same samples      {csv_s:6.2f} s  ({csv.stat().st_size / 1e6:.1f} MB)")
        messages = messages_of(t, q, names=NAMES)
        for kind in ("ros1", "ros2-sqlite3", "ros2-mcap"):
            bag = write_bag(folder / kind, kind, messages)
            bag_s, demo = best(lambda: pi2kcca.load_demonstration_bag(bag, "/joint_states",
                                                                      NAMES, 0.01))
            size = sum(p.stat().st_size for p in ([bag] if bag.is_file() else bag.iterdir()))
            difference = np.max(np.abs(demo.positions - reference.positions))
            print(f"  {kind:<28} {bag_s:6.2f} s  ({size / 1e6:.1f} MB, {N / bag_s:,.0f} "
                  f"messages/s; max |bag - CSV| {difference:.1e})")


if __name__ == "__main__":
    main()
