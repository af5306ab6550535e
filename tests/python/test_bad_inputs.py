"""The census of bad inputs (issue 16): every input of the corpus in bad_inputs/, by class,
refused cleanly (no crash, hang, traceback, unclear message or silent acceptance), and every
valid control accepted.

The census runs once for the module (bad_inputs.census: one worker process per class, two
classes at a time on two cores, ~30 s) and its table is printed at the end of this file's
tests; ``python tests/python/bad_inputs --defects`` prints the same table, and every case that
did not end as it should, without pytest.
"""

import bad_inputs
import pytest
from bad_inputs.census import census as run_census
from bad_inputs.census import defects
from bad_inputs.census import table as census_table

CLASSES = bad_inputs.class_names()


@pytest.fixture(scope="module")
def census():
    return run_census()


def test_the_corpus_holds_at_least_300_distinct_bad_inputs():
    cases = [case for name in CLASSES for case in bad_inputs.cases_of(name)]
    bad = [case for case in cases if case.expect == "refuse"]
    assert len(bad) >= 300, len(bad)
    assert len({case.name for case in cases}) == len(cases), "case names are not unique"
    # No input counted twice: each case's description of its input is its own.
    assert len({(case.cls, case.text) for case in cases}) == len(cases)
    for name in CLASSES:
        mine = bad_inputs.cases_of(name)
        assert sum(case.expect == "refuse" for case in mine) >= 20, name
        assert sum(case.expect == "accept" for case in mine) >= 1, name


@pytest.mark.parametrize("name", CLASSES)
def test_bad_inputs_are_refused_cleanly(census, name):
    pairs = [(case, outcome) for case, outcome in census[name] if case.expect == "refuse"]
    found = defects(pairs)
    if found:  # (without pytest's dump of the whole census)
        pytest.fail(f"{len(found)} of {len(pairs)} bad inputs:\n" + "\n".join(found),
                    pytrace=False)


@pytest.mark.parametrize("name", CLASSES)
def test_valid_controls_are_accepted(census, name):
    pairs = [(case, outcome) for case, outcome in census[name] if case.expect == "accept"]
    found = defects(pairs)
    if found:
        pytest.fail(f"{len(found)} of {len(pairs)} controls:\n" + "\n".join(found),
                    pytrace=False)


def test_the_census_table(census, capsys):
    table = census_table(census)
    assert table.count("\n") == len(CLASSES) + 2
    with capsys.disabled():
        print("\n\nThe census of bad inputs (tests/python/bad_inputs):\n" + table)
