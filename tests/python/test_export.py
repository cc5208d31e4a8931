"""`dualarm-vdc export` (jobs.export): a run's LCM log and a per-cycle record as MCAP, read back with the `mcap`
package's own reader and checked against the source: the channels, each channel's JSON schema, the number of
messages per channel, and the values of messages (every field of sampled events, NaN as null); and the same
log decoded as lcm-spy decodes it, with the Java types `make lcm-java` builds."""
import base64
import json
import pathlib
import shutil
import subprocess

import lcm
import numpy as np
import pytest
from mcap.reader import make_reader

from dualarm_vdc import __version__
from dualarm_vdc.core import logs
from dualarm_vdc.core.paths import ROOT
from dualarm_vdc.jobs import export as X
from dualarm_vdc.jobs import run as runner


def read_mcap(path):
    with open(path, "rb") as f:
        r = make_reader(f)
        summary = r.get_summary()
        meta = {m.name: dict(m.metadata) for m in r.iter_metadata()}
        msgs = {}
        for schema, channel, message in r.iter_messages():
            msgs.setdefault(channel.topic, []).append((message.log_time, json.loads(message.data)))
    return summary, meta, msgs


def conforms(value, schema) -> bool:
    """value against the subset of JSON schema the exporter writes (types, fixed lengths, required keys)."""
    t = schema.get("type")
    types = t if isinstance(t, list) else [t]
    if value is None:
        return "null" in types
    if "object" in types:
        return (isinstance(value, dict) and all(k in value for k in schema["required"]) and
                all(conforms(value[k], s) for k, s in schema["properties"].items()))
    if "array" in types:
        n = len(value) if isinstance(value, list) else -1
        return (n >= schema.get("minItems", 0) and n <= schema.get("maxItems", n) and
                all(conforms(v, schema["items"]) for v in value))
    if "integer" in types:
        return isinstance(value, int) and not isinstance(value, bool)
    if "number" in types:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if "string" in types:
        return isinstance(value, str)
    return "boolean" in types and isinstance(value, bool)


@pytest.fixture(scope="module")
def paper_log(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    assert runner.main(["--out", str(out), "--progress", "never", "--no-figures", "--set", "run.duration=0.4",
                        "--set", "run.algorithms=[1]"]) == 0
    return out / "algorithm_1.lcmlog"


def test_an_lcm_log_reads_back_channel_by_channel(paper_log, tmp_path):
    dst = tmp_path / "paper.mcap"
    assert X.main([str(paper_log), "--out", str(dst)]) == 0
    summary, meta, msgs = read_mcap(dst)
    # the source, event by event
    src, counts = {}, {}
    for ev in lcm.EventLog(str(paper_log), "r"):
        counts[ev.channel] = counts.get(ev.channel, 0) + 1
        src.setdefault(ev.channel, []).append(ev)
    assert {"DUALARM_STATE", "DUALARM_COMMAND", "DUALARM_DIAG", "DUALARM_TRUTH"} <= set(counts)
    topics = {c.topic: c for c in summary.channels.values()}
    assert set(topics) == set(counts)                                   # every channel, no other
    assert {t: len(m) for t, m in msgs.items()} == counts               # every event
    assert {topics[t].id: n for t, n in counts.items()} == dict(summary.statistics.channel_message_counts)
    types = logs.types()
    for topic, ch in topics.items():
        schema = summary.schemas[ch.schema_id]
        assert schema.encoding == "jsonschema" and ch.message_encoding == "json"
        cls = types[topic.rsplit("_", 1)[1]]
        js = json.loads(schema.data)
        assert js["title"] == f"dualarm.{cls.__name__}" and set(js["properties"]) == set(cls.__slots__)
        assert all(conforms(d, js) for _, d in msgs[topic])
        # values: the first, a middle and the last event, every field, against lcm's own decode
        for i in (0, len(src[topic]) // 2, len(src[topic]) - 1):
            ev = src[topic][i]
            t_ns, doc = msgs[topic][i]
            assert t_ns == ev.timestamp * 1000
            m = cls.decode(ev.data)
            for f, tn in zip(cls.__slots__, cls.__typenames__):
                want = getattr(m, f)
                if tn == "byte":
                    assert base64.b64decode(doc[f]) == bytes(want), (topic, f)
                elif tn == "string":
                    assert doc[f] == want, (topic, f)
                else:
                    got = np.array(doc[f], dtype=float)
                    assert np.array_equal(got, np.array(want, dtype=float), equal_nan=True), (topic, f)
    assert meta["dualarm-vdc"]["version"] == __version__
    assert meta["dualarm-vdc"]["source"] == str(paper_log)
    assert meta["run_info"] == {"writer": "dp_sim", "version": __version__}  # the log's RUN event


def test_a_record_with_nan_and_static_arrays(tmp_path):
    src = tmp_path / "algorithm_1.npz"
    n = 50
    t = np.arange(n) * 1e-3
    q = np.random.default_rng(1).standard_normal((n, 2, 7))
    q[10, 1, 3] = np.nan                                         # a NaN is written as null
    status = np.zeros(n, np.int32)
    status[20:] = -36
    jump_t = np.array([0.5, 0.7])
    np.savez(src, t=t, q=q, status=status, jump_t=jump_t, jump=np.ones((2, 2, 6)))
    assert X.main([str(src)]) == 0
    summary, meta, msgs = read_mcap(src.with_suffix(".mcap"))
    assert set(msgs) == {"/record", "/record_static"}
    assert len(msgs["/record"]) == n and len(msgs["/record_static"]) == 1
    schemas = {c.topic: json.loads(summary.schemas[c.schema_id].data) for c in summary.channels.values()}
    assert set(schemas["/record"]["properties"]) == {"t", "q", "status"}
    assert all(conforms(d, schemas["/record"]) for _, d in msgs["/record"])
    times = [t_ns for t_ns, _ in msgs["/record"]]
    assert times == [round(v * 1e9) for v in t]
    back = np.array([np.array(d["q"], dtype=float) for _, d in msgs["/record"]])
    assert np.array_equal(back, q, equal_nan=True) and msgs["/record"][10][1]["q"][1][3] is None
    assert [d["status"] for _, d in msgs["/record"]] == status.tolist()
    static = msgs["/record_static"][0][1]
    assert static["jump_t"] == jump_t.tolist() and np.array(static["jump"]).shape == (2, 2, 6)


def test_bad_input_is_an_error_not_a_crash(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("x")
    assert X.main([str(tmp_path / "missing.lcmlog")]) == 2
    assert X.main([str(tmp_path / "notes.txt")]) == 2
    np.savez(tmp_path / "no_time.npz", q=np.zeros((3, 2)))
    assert X.main([str(tmp_path / "no_time.npz")]) == 2
    err = capsys.readouterr().err
    assert "no such file" in err and "not an LCM log" in err and "no per-cycle time" in err and "not a record of ours" in err


@pytest.mark.skipif(shutil.which("javac") is None or shutil.which("jar") is None,
                    reason="no JDK (javac, jar) on this machine: the Java LCM types for lcm-spy cannot be built")
def test_lcm_spy_decodes_every_event_with_our_java_types(paper_log, tmp_path):
    """`make lcm-java` builds the Java types; lcm-spy's own type database (lcm.spy.LCMTypeDatabase, by
    fingerprint) finds a class for every event of the log, and each decodes."""
    r = subprocess.run(["make", "-s", "lcm-java"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    jar = ROOT / "build" / "lcm" / "java" / "dualarm_lcm_types.jar"
    lcm_jar = pathlib.Path(lcm.__file__).parents[1] / "share" / "java" / "lcm.jar"
    cp = f"{lcm_jar}:{jar}:{tmp_path}"
    r = subprocess.run(["javac", "-nowarn", "-cp", cp, "-d", str(tmp_path), str(ROOT / "tests" / "java" / "DecodeLog.java")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    r = subprocess.run(["java", "-Djava.awt.headless=true", "-cp", cp, "DecodeLog", str(paper_log)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    rows = {line.split()[0]: line.split()[1:] for line in r.stdout.splitlines() if line.startswith("DUALARM_")}
    counts = {}
    for ev in lcm.EventLog(str(paper_log), "r"):
        counts[ev.channel] = counts.get(ev.channel, 0) + 1
    types = logs.types()
    assert set(rows) == set(counts)
    for ch, (cls, ok, unknown, failed) in rows.items():
        assert cls == f"dualarm.{types[ch.rsplit('_', 1)[1]].__name__}"
        assert (int(ok), int(unknown), int(failed)) == (counts[ch], 0, 0), ch
