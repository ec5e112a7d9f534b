"""The results store: only its own files removed, one writer, damaged files named."""

import json
import math
import os
import pickle
import subprocess
import sys
import zlib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import rockslide as rs
from rockslide.io.store import JOURNAL, JOURNAL_V1, LOCK, META, RECORD_HEAD, VERSION, RunStore, encode, read_records

INPUTS = {"kind": "test", "a": 1}


def row(f, a):
    return {"frequency": f, "amplitude": a, "class": "rest"}


def test_metadata_has_a_format_version(tmp_path):
    st = RunStore(tmp_path / "s.parquet", INPUTS)
    st.append(row(1.0, 2.0))
    st.close()
    meta = json.loads((tmp_path / "s.parquet" / META).read_text())
    assert meta["version"] == VERSION and meta["format"] == "rockslide-store" and meta["inputs"] == INPUTS
    assert not (tmp_path / "s.parquet" / LOCK).exists()


def test_overwrite_removes_only_a_store_rockslide_wrote(tmp_path):
    other = tmp_path / "photos"
    other.mkdir()
    (other / "holiday.jpg").write_text("precious")
    with pytest.raises(rs.ParameterError, match="not removed"):
        RunStore(other, INPUTS, overwrite=True)
    assert (other / "holiday.jpg").read_text() == "precious"
    plain = tmp_path / "notes.txt"
    plain.write_text("keep me")
    with pytest.raises(rs.ParameterError, match="not removed"):
        RunStore(plain, INPUTS, overwrite=True)
    assert plain.read_text() == "keep me"
    st = RunStore(tmp_path / "s.parquet", INPUTS)
    st.append(row(1.0, 2.0))
    st.close()
    st = RunStore(tmp_path / "s.parquet", {"kind": "other"}, overwrite=True)
    assert st.load() == []
    st.close()


def test_a_damaged_part_or_metadata_is_named_and_nothing_is_appended(tmp_path):
    path = tmp_path / "s.parquet"
    st = RunStore(path, INPUTS)
    st.append(row(1.0, 2.0))
    st.close()
    part = next(path.glob("part-*.parquet"))
    part.write_bytes(b"garbage, not parquet")
    before = sorted(p.name for p in path.iterdir())
    with pytest.raises(rs.ParameterError) as err:
        RunStore(path, INPUTS)
    assert part.name in str(err.value)
    assert sorted(p.name for p in path.iterdir()) == before  # no journal, no lock left behind
    (path / META).write_text("{not json")
    with pytest.raises(rs.ParameterError, match=META):
        RunStore(path, INPUTS)


def test_one_writer_at_a_time_and_a_stale_lock_is_taken_over(tmp_path):
    path = tmp_path / "s.parquet"
    first = RunStore(path, INPUTS)
    # another process is refused while this one writes
    code = f"from rockslide.io.store import RunStore\nRunStore({str(path)!r}, {INPUTS!r})\n"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0 and f"process {os.getpid()} holds its lock" in proc.stderr
    first.close()
    # a lock left by a process that has ended
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    (path / LOCK).write_text(dead.stdout.strip())
    st = RunStore(path, INPUTS)
    assert (path / LOCK).read_text() == str(os.getpid())
    st.close()


def test_cli_checks_output_paths_before_any_work(tmp_path, capsys):
    from rockslide.cli import main

    missing = tmp_path / "no-such-dir"
    assert main(["simulate", "--plot", str(missing / "x.png")]) == 2
    assert main(["map", "--fmin", "0.5", "--fmax", "0.5", "--out", str(missing / "m.parquet")]) == 2
    assert main(["fragility", "--records", "examples", "--pga", "1,2", "--out", str(tmp_path / "f"),
                 "--plot", str(missing / "f.png")]) == 2  # fmt: skip
    err = capsys.readouterr().err
    assert err.count("does not exist") == 3 and "Traceback" not in err
    assert not (tmp_path / "f").exists()  # nothing started
    photos = tmp_path / "photos"
    photos.mkdir()
    (photos / "a.jpg").write_text("x")
    assert main(["map", "--fmin", "0.5", "--fmax", "0.5", "--out", str(photos), "--overwrite"]) == 2
    assert (photos / "a.jpg").exists()


def test_a_map_whose_runs_all_fail_says_so_with_its_own_status(capsys):
    from rockslide.cli import ALL_FAILED, main

    argv = ["map", "--preset", "housner-block", "--set", "mu=3", "--set", "mu0=0", "--fmin", "0.5", "--fmax", "0.5",
            "--amin", "5", "--amax", "6", "--astep", "1", "--quiet", "--workers", "1"]  # fmt: skip
    assert main(argv) == ALL_FAILED == 3
    assert "2 of 2 runs failed" in capsys.readouterr().err


def test_a_scheduler_address_that_is_not_one_is_a_clean_error(capsys):
    from rockslide.cli import main

    for bad in ("foo", "tcp://host:99999999", "http://127.0.0.1:8786"):
        assert main(["map", "--preset", "housner-block", "--fmin", "0.5", "--fmax", "0.5", "--scheduler", bad, "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("tcp://HOST:PORT") == 3 and "Traceback" not in err


def test_a_numerical_breakdown_ends_the_run_failed():
    # rates beyond floating point end the run at once: as an arithmetic error inside a step, or
    # (stepping the tilt alone, dynamics.pivot) as steps that never become finite
    res = rs.simulate(rs.preset("nozaki2009"), rs.Sine(1e50, 1.2), 1.0)
    assert res.status == "failed" and res.t_end < 1e-6, (res.status, res.t_end)
    assert "Numerical breakdown" in res.message or "Step size fell below its floor" in res.message, res.message


def test_inputs_that_make_no_sense_are_refused():
    with pytest.raises(rs.ParameterError, match="fixed step of at most"):
        rs.simulate(rs.preset("housner-block"), rs.Sine(3.0, 1.2), 1.0, method="rk4", dt=1.0)
    alpha = 0.5281  # atan(0.7 / 1.2) = 0.52807
    with pytest.raises(rs.ParameterError, match="tipping angle"):
        rs.simulate(rs.preset("housner-block"), rs.Sine(0.0, 1.0), 1.0, theta0=alpha)
    assert rs.simulate(rs.preset("housner-block"), rs.Sine(0.0, 1.0), 0.5, theta0=0.52).status in ("completed", "overturned")
    from rockslide.cli import main

    assert main(["map", "--amin", "-5", "--fmin", "0.5", "--fmax", "0.5"]) == 2


class _Text(str):
    """A subclass of str (as NumPy's str_ is one): a row holding one is made strict JSON."""


def _expected(v):
    """What strict JSON makes of a value (the old journal's rule, written here independently)."""
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v) if math.isfinite(v) else None
    if isinstance(v, str):
        return str(v)
    if isinstance(v, (list, tuple)):
        return [_expected(x) for x in v]
    return v


def _same(a, b) -> bool:
    """Equal value for value and type for type (-0.0 is not 0.0)."""
    if type(a) is not type(b):
        return False
    if isinstance(a, list):
        return len(a) == len(b) and all(map(_same, a, b))
    return repr(a) == repr(b)


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    st.dictionaries(
        st.text(max_size=8).filter(lambda k: k not in ("frequency", "amplitude")),
        st.one_of(
            st.text(),
            st.text(max_size=4).map(_Text),
            st.integers(-(2**63), 2**63 - 1),  # (Parquet holds 64-bit integers)
            st.floats(),
            st.just(-0.0),
            st.booleans(),
            st.none(),
            st.floats(allow_nan=False).map(np.float64),
            st.integers(-5, 5).map(np.int64),
        ),  # fmt: skip
        max_size=8,
    )
)
def test_a_row_kept_in_memory_is_the_row_a_reader_of_the_journal_gets(tmp_path, values):
    # the rows the store folds into its parts are those a reader after a kill would read, and
    # both are what strict JSON makes of the row: value for value and type for type
    store = RunStore(tmp_path / f"s{abs(hash(json.dumps(list(values))))}.parquet", INPUTS, overwrite=True)
    data = {"frequency": 1.0, "amplitude": 2.0, **values}
    try:
        store.append(data)
        read = read_records((store.path / JOURNAL).read_bytes())[-1]
        kept = store._pending[-1]
    finally:
        store.close()
    assert list(kept) == list(read) == list(data)
    for k, v in data.items():
        assert _same(kept[k], read[k]) and _same(read[k], _expected(v)), k


def test_a_row_with_lists_or_keys_that_are_not_text_is_kept_as_strict_json_reads_it(tmp_path):
    store = RunStore(tmp_path / "s.parquet", INPUTS)
    try:
        store.append({"frequency": 1.0, "amplitude": 2.0, "pair": (1, 2.5), 7: "seven"})
        read = read_records((store.path / JOURNAL).read_bytes())
        kept = store._pending[-1]
    finally:
        store.close()
    assert read == [kept] == [{"frequency": 1.0, "amplitude": 2.0, "pair": [1, 2.5], "7": "seven"}]


def test_rows_that_are_mappings_but_not_dicts_are_kept_as_dicts(tmp_path):
    from types import MappingProxyType

    store = RunStore(tmp_path / "s.parquet", INPUTS)
    try:
        store.extend([MappingProxyType({"frequency": 1.0, "amplitude": 2.0}), {"frequency": 1.5, "amplitude": 2.0}])
        read = read_records((store.path / JOURNAL).read_bytes())
    finally:
        store.close()
    assert read == [{"frequency": 1.0, "amplitude": 2.0}, {"frequency": 1.5, "amplitude": 2.0}]


def _new_store(path):
    """A closed store at ``path`` with no rows: its metadata only."""
    RunStore(path, INPUTS).close()
    return path


def _record(r):
    return encode(r)[0]


EVENTS = '[{"t": 0.5, "kind": "impact", "site": "A"}, {"t": 0.75, "kind": "seated", "site": null}]'


def test_a_journal_cut_short_by_a_kill_keeps_every_whole_record_before_the_cut(tmp_path):
    path = _new_store(tmp_path / "s.parquet")
    rows = [{**row(1.0, a), "events": EVENTS} for a in (1.0, 2.0, 3.0, 4.0)]
    whole = b"".join(map(_record, rows))
    for cut in (1, 3, RECORD_HEAD.size, len(_record(row(1.0, 5.0))) - 1):
        assert read_records(whole + _record(row(1.0, 5.0))[:cut]) == rows, cut
    assert read_records(whole + bytes(RECORD_HEAD.size)) == rows  # a head of zeros (n = 0, CRC of nothing)
    (path / JOURNAL).write_bytes(whole + _record(row(1.0, 5.0))[:-3])  # the fifth cut in its last bytes
    assert RunStore.read(path) == rows
    st = RunStore(path, INPUTS)  # a writer folds what the killed one left
    assert st.load() == rows
    st.append(row(1.0, 5.0))
    st.close()
    assert not (path / JOURNAL).exists()
    assert [r["amplitude"] for r in RunStore.read(path)] == [1.0, 2.0, 3.0, 4.0, 5.0]


def test_a_damaged_journal_record_costs_that_record_only(tmp_path):
    rows = [{**row(1.0, a), "events": EVENTS} for a in (1.0, 2.0, 3.0, 4.0)]
    recs = [_record(r) for r in rows]
    at = len(recs[0]) + RECORD_HEAD.size + 40  # a byte of the second record's payload
    assert at + 100 < len(recs[0]) + len(recs[1])  # (the damage below stays within it)
    for damage in (lambda d: d.__setitem__(at, d[at] ^ 0xFF), lambda d: d.__setitem__(slice(at, at + 100), bytes(100))):
        data = bytearray(b"".join(recs))
        damage(data)
        assert read_records(bytes(data)) == [rows[0], rows[2], rows[3]]
    hole = bytearray(b"".join(recs))
    hole[len(recs[0]) : len(recs[0]) + 20] = bytes(20)  # the second record's head and start zeroed
    assert read_records(bytes(hole)) == [rows[0], rows[2], rows[3]]
    assert read_records(b"".join(recs)[: RECORD_HEAD.size - 1]) == []  # not even a whole head
    # the writer that opens the store keeps the rows of a damaged journal
    path = _new_store(tmp_path / "s.parquet")
    (path / JOURNAL).write_bytes(bytes(hole))
    RunStore(path, INPUTS).close()
    assert RunStore.read(path) == [rows[0], rows[2], rows[3]]


class _Runs:
    """A pickle that would run a command when read by an unrestricted reader."""

    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (os.mkdir, (self.marker,))


def _framed(payload):
    return RECORD_HEAD.pack(len(payload), zlib.crc32(payload)) + payload


def test_a_journal_record_that_is_not_a_row_of_plain_values_is_not_read(tmp_path):
    marker = str(tmp_path / "ran")
    base = {"frequency": 1.0, "amplitude": 2.0}
    bad = [
        pickle.dumps({**base, "x": _Runs(marker)}, protocol=5),  # a function called on reading
        pickle.dumps({**base, "x": np.float64(1)}, protocol=5),  # a class named
        pickle.dumps({**base, "x": [1, 2]}, protocol=5),  # a list: not a value a pickled row holds
        pickle.dumps([base, [1, 2]], protocol=5),  # a list of rows with one that is not a dict
        pickle.dumps((base,), protocol=5),  # rows as a tuple, not the list a record holds
        pickle.dumps([], protocol=5),  # no rows
        pickle.dumps([{**base, "x": float("nan")}], protocol=5),  # an undefined number (strict JSON's None)
        # malformed pickles (REDUCE with nothing callable, BUILD on a dict): no error escapes
        b"\x80\x05\x95\x05\x00\x00\x00\x00\x00\x00\x00K\x01)R.",
        b"\x80\x05\x95\x05\x00\x00\x00\x00\x00\x00\x00}}b.",
        b'{"frequency": 1.0, "amplitude": ',  # JSON cut short
        b'["frequency"]',
    ]
    for payload in bad:
        got = read_records(_record(row(1.0, 1.0)) + _framed(payload) + _record(row(1.0, 3.0)))
        assert got == [row(1.0, 1.0), row(1.0, 3.0)], payload
    assert not os.path.exists(marker)


class _Len:
    """A pickle that calls ``len`` when read."""

    def __reduce__(self):
        return (len, ("ab",))


def test_a_journal_record_that_calls_a_function_by_a_registered_extension_code_is_not_read():
    import copyreg

    copyreg.add_extension("builtins", "len", 240)
    try:
        pickle.loads(pickle.dumps(len, protocol=5))  # an ordinary reader met the code: cached
        payload = pickle.dumps({"frequency": 1.0, "amplitude": 2.0, "x": _Len()}, protocol=5)
        assert b"\x82\xf0" in payload  # (EXT1 240: the function by its code, not its name)
        assert pickle.loads(payload)["x"] == 2  # what an unchecked reader would run
        assert read_records(_framed(payload) + _record(row(1.0, 3.0))) == [row(1.0, 3.0)]
    finally:
        copyreg.remove_extension("builtins", "len", 240)


def test_a_version_1_store_left_by_a_kill_is_read_and_goes_on_as_this_version(tmp_path):
    path = tmp_path / "s.parquet"
    path.mkdir()
    (path / META).write_text(json.dumps({"format": "rockslide-store", "version": 1, "inputs": INPUTS}))
    lines = [json.dumps(row(1.0, 1.0)), json.dumps(row(1.0, 2.0)), json.dumps(row(1.0, 3.0))[:-4]]
    (path / JOURNAL_V1).write_text("\n".join(lines))
    assert RunStore.read(path) == [row(1.0, 1.0), row(1.0, 2.0)]
    assert json.loads((path / META).read_text())["version"] == 1  # a reader rewrites nothing
    st = RunStore(path, INPUTS)
    st.append(row(1.0, 3.0))
    st.close()
    assert not (path / JOURNAL_V1).exists() and json.loads((path / META).read_text())["version"] == VERSION == 3
    assert RunStore.read(path) == [row(1.0, a) for a in (1.0, 2.0, 3.0)]


def test_a_version_2_journal_of_a_pickle_per_row_is_read_and_goes_on_as_this_version(tmp_path):
    # version 2 wrote each row's own pickle; a journal left by a kill is read as it was written
    path = tmp_path / "s.parquet"
    path.mkdir()
    (path / META).write_text(json.dumps({"format": "rockslide-store", "version": 2, "inputs": INPUTS}))
    records = [_framed(pickle.dumps(row(1.0, a), protocol=5)) for a in (1.0, 2.0)]
    (path / JOURNAL).write_bytes(b"".join(records) + _framed(pickle.dumps(row(1.0, 3.0), protocol=5))[:-3])
    assert RunStore.read(path) == [row(1.0, 1.0), row(1.0, 2.0)]
    st = RunStore(path, INPUTS)
    st.extend([row(1.0, 3.0), row(1.0, 4.0)])
    st.close()
    assert json.loads((path / META).read_text())["version"] == VERSION
    assert RunStore.read(path) == [row(1.0, a) for a in (1.0, 2.0, 3.0, 4.0)]


def test_rows_appended_together_are_one_record_and_a_kill_in_it_loses_only_them(tmp_path):
    store = RunStore(tmp_path / "s.parquet", INPUTS)
    try:
        store.append(row(1.0, 1.0))
        store.extend([row(1.0, a) for a in (2.0, 3.0, 4.0)])
        data = (store.path / JOURNAL).read_bytes()
        kept = list(store._pending)
    finally:
        store.close()
    first = len(_record(row(1.0, 1.0)))
    n = RECORD_HEAD.unpack_from(data, first)[0]
    assert len(data) == first + RECORD_HEAD.size + n  # the three rows: one record after the first row's
    assert read_records(data) == kept == [row(1.0, a) for a in (1.0, 2.0, 3.0, 4.0)]
    for cut in (first + 1, first + RECORD_HEAD.size + n // 2, len(data) - 1):
        assert read_records(data[:cut]) == [row(1.0, 1.0)], cut


def test_rows_appended_together_keep_their_order_and_each_its_strict_json_where_not_plain(tmp_path):
    rows = [row(1.0, 1.0), {**row(1.0, 2.0), "x": float("inf")}, row(1.0, 3.0), {**row(1.0, 4.0), "x": np.float64(0.5)},
            row(1.0, 5.0)]  # fmt: skip
    store = RunStore(tmp_path / "s.parquet", INPUTS)
    try:
        store.extend(rows)
        read = read_records((store.path / JOURNAL).read_bytes())
        kept = list(store._pending)
    finally:
        store.close()
    expected = [row(1.0, 1.0), {**row(1.0, 2.0), "x": None}, row(1.0, 3.0), {**row(1.0, 4.0), "x": 0.5}, row(1.0, 5.0)]
    assert read == kept == expected
    assert type(read[3]["x"]) is float
