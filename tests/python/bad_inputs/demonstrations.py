"""Recorded demonstrations (load_demonstration_csv, resample_demonstration): CSV files that are not
recordings, bad cells, times and steps."""

from __future__ import annotations

from bad_inputs import CSV, FILE_ERRORS, INF, NAN, Corpus, write
from bad_inputs.task_files import edit

GOOD_CSV = "time,q1,q2\n" + "".join(f"{t / 10:g},{0.1 * t:g},{-0.05 * t:g}\n"
                                    for t in range(21))


def csv_cases(corpus: Corpus) -> None:
    import pi2kcca

    def bad(name, content, words, what, dt=0.01, **options):
        def call(folder, content=content, dt=dt):
            path = write(folder, "demo.csv", content)
            return pi2kcca.load_demonstration_csv(path, dt)
        corpus.api(CSV, f"csv-{name}", call, what, words, errors=FILE_ERRORS, **options)

    rows = GOOD_CSV.splitlines()
    for label, content, words in [
        ("empty", "", ("demo.csv",)),
        ("only-a-header", "time,q1,q2\n", ("demo.csv", "2 samples")),
        ("one-sample", "time,q1\n0,1\n", ("demo.csv", "2 samples")),
        ("one-column", "time\n0\n1\n2\n", ("demo.csv", "column")),
        ("text-cell", edit(GOOD_CSV, "0.5,0.5,-0.25", "0.5,abc,-0.25"), ("line 7", "'abc'")),
        ("empty-cell", edit(GOOD_CSV, "0.5,0.5,-0.25", "0.5,,-0.25"), ("line 7",)),
        ("trailing-comma", edit(GOOD_CSV, "0.5,0.5,-0.25", "0.5,0.5,-0.25,"), ("line 7",)),
        ("short-row", edit(GOOD_CSV, "0.5,0.5,-0.25", "0.5,0.5"), ("line 7", "columns")),
        ("long-row", edit(GOOD_CSV, "0.5,0.5,-0.25", "0.5,0.5,-0.25,1"), ("line 7", "columns")),
        ("nan-position", edit(GOOD_CSV, "0.5,0.5,-0.25", "0.5,nan,-0.25"), ("position",)),
        ("inf-position", edit(GOOD_CSV, "0.5,0.5,-0.25", "0.5,inf,-0.25"), ("position",)),
        ("nan-time", edit(GOOD_CSV, "0.5,0.5,-0.25", "nan,0.5,-0.25"), ("time",)),
        ("overflowing-number", edit(GOOD_CSV, "0.5,0.5,-0.25", "0.5,1e999,-0.25"),
         ("position",)),
        ("huge-positions", "time,q1\n0,-1.7e308\n0.5,1.7e308\n1,-1.7e308\n", ("overflow",)),
        ("samples-1e-300-apart", "time,q1\n0,0\n1e-300,1\n2e-300,0\n1,0\n", ("demo.csv",)),
        ("time-backwards", "\n".join(rows[:5] + [rows[6], rows[5]] + rows[7:]) + "\n",
         ("strictly increasing",)),
        ("time-repeated", edit(GOOD_CSV, "0.5,0.5,-0.25", "0.4,0.5,-0.25"),
         ("strictly increasing",)),
        ("time-decreasing", "time,q1\n2,0\n1,1\n0,2\n", ("strictly increasing",)),
        ("semicolons", GOOD_CSV.replace(",", ";"), ("demo.csv",)),
        ("tabs", GOOD_CSV.replace(",", "\t"), ("demo.csv",)),
        ("decimal-commas", "time;q1\n0;0,5\n1;1,5\n", ("demo.csv",)),
        ("binary", bytes(range(256)) * 8, ("demo.csv",)),
        ("nul-bytes", b"\x00" * 100, ("demo.csv",)),
        ("not-utf8-cell", GOOD_CSV.encode().replace(b"0.5,0.5", b"0.5,\x95"), ("\\x95",)),
        ("utf16", GOOD_CSV.encode("utf-16"), ("demo.csv", "is not a number")),
        ("two-header-lines", "time,q1,q2\nt,a,b\n" + "\n".join(rows[1:]) + "\n",
         ("line 2",)),
        ("header-too-short", "time,q1\n" + "\n".join(rows[1:]) + "\n", ("columns",)),
        ("header-after-data", "\n".join(rows[:3] + ["time,q1,q2"] + rows[3:]) + "\n",
         ("line 4",)),
        ("shorter-than-dt", "time,q1\n0,0\n0.001,1\n", ("shorter than dt",)),
        ("json", '{"time": [0, 1], "q1": [0, 1]}', ("demo.csv",)),
        ("quoted-numbers", '"time","q1"\n"0","1"\n"1","2"\n', ("demo.csv",)),
        ("header-names-a-time-twice", "time,time\n0,1\n1,2\n", ("demo.csv",)),
    ]:
        if label == "header-names-a-time-twice":
            continue  # a column may be named like any other: not a bad input
        bad(label, content, words, f"a recording: {label.replace('-', ' ')}")
    for label, dt, words in [("nan", NAN, ("dt",)), ("inf", INF, ("dt",)), ("zero", 0.0, ("dt",)),
                             ("negative", -0.01, ("dt",)), ("huge", 1e300, ("dt",)),
                             ("text", "0.01", ("dt",)), ("none", None, ("dt",)),
                             ("longer-than-the-recording", 5.0, ("dt",))]:
        bad(f"dt-{label}", GOOD_CSV, words, f"a good recording with dt = {dt!r}", dt=dt)
    for label, make, words in [
        ("missing", lambda f: f / "missing.csv", ("missing.csv",)),
        ("directory", lambda f: f, ("directory",)),
        ("path-none", lambda f: None, ("load_demonstration_csv",)),
        ("path-number", lambda f: 7, ("load_demonstration_csv",)),
        ("path-through-a-file", lambda f: write(f, "r.csv", GOOD_CSV) / "r.csv", ("r.csv",)),
    ]:
        corpus.api(CSV, f"csv-file-{label}",
                   lambda folder, m=make: pi2kcca.load_demonstration_csv(m(folder), 0.01),
                   f"load_demonstration_csv: {label}", words, errors=FILE_ERRORS)

    # resample_demonstration, the same reader's second half, from arrays.
    import numpy as np

    t, q = np.linspace(0, 1, 11), np.zeros((11, 2))
    for label, call, words in [
        ("rows-mismatch", lambda: pi2kcca.resample_demonstration(t, q[:5], 0.01),
         ("positions",)),
        ("times-2d", lambda: pi2kcca.resample_demonstration(q, q, 0.01), ("times",)),
        ("positions-1d", lambda: pi2kcca.resample_demonstration(t, t, 0.01), ("positions",)),
        ("names-mismatch", lambda: pi2kcca.resample_demonstration(t, q, 0.01, ["a"]),
         ("joint_names",)),
        ("names-not-strings", lambda: pi2kcca.resample_demonstration(t, q, 0.01, [1, 2]),
         ("joint_names",)),
        ("no-joints", lambda: pi2kcca.resample_demonstration(t, np.zeros((11, 0)), 0.01),
         ("joint",)),
        ("one-sample", lambda: pi2kcca.resample_demonstration(t[:1], q[:1], 0.01),
         ("2 samples",)),
        ("times-nan", lambda: pi2kcca.resample_demonstration(np.full(11, NAN), q, 0.01),
         ("times",)),
        ("times-reversed", lambda: pi2kcca.resample_demonstration(t[::-1], q, 0.01),
         ("strictly increasing",)),
        ("positions-text", lambda: pi2kcca.resample_demonstration(t, [["a", "b"]] * 11, 0.01),
         ("positions",)),
        ("dt-negative", lambda: pi2kcca.resample_demonstration(t, q, -1.0), ("dt",)),
    ]:
        corpus.api(CSV, f"csv-resample-{label}", lambda folder, c=call: c(),
                   f"resample_demonstration: {label}", words)

    for label, content in [("the-recording", GOOD_CSV),
                           ("no-header", "\n".join(rows[1:]) + "\n"),
                           ("comments-and-blank-lines", "# recorded\n\n" + GOOD_CSV + "\n\n"),
                           ("windows-line-ends", GOOD_CSV.replace("\n", "\r\n")),
                           ("spaces-around-cells", GOOD_CSV.replace(",", " , ")),
                           ("times-not-from-zero", "time,q1\n10,0\n10.5,1\n11,0\n")]:
        corpus.control(CSV, f"csv-control-{label}",
                       lambda folder, c=content: pi2kcca.load_demonstration_csv(
                           write(folder, "demo.csv", c), 0.01), f"a good recording: {label}")
