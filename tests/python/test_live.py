"""`dualarm-vdc live` (franka.live): the run's scene in Foxglove's own messages. Into an MCAP file, read back with
the `mcap` reader and decoded by protobuf from the file's own schemas: a body entity per drawn body whose
meshes have the model's triangles, each frame's transforms where the truth puts the box, and the force's arrow
exactly when there is a contact force, as long as it. Over the Foxglove WebSocket on 127.0.0.1: a client
subscribes and receives the frames' contact force."""
import asyncio
import json
import struct
import threading

import numpy as np
import pytest
from mcap.reader import make_reader

from dualarm_vdc.franka import cell, live, replay
from dualarm_vdc.franka import scene as S
from dualarm_vdc.model import spatial_run


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """A synthetic cell truth: 0.5 s, the box sinking 5 cm and a force of 10 N after 0.25 s."""
    d = tmp_path_factory.mktemp("live")
    sc = spatial_run.load(cell.DUAL_FR3, [])
    s = S.cell_setup(sc)
    n = 500
    t = np.arange(n) * 1e-3
    z = np.linspace(0.0, -0.05, n)
    np.savez(d / "truth_algorithm_1.npz", t=t, q=np.repeat(s.q0[None], n, axis=0),
             box_p=s.box_p + np.c_[np.zeros(n), np.zeros(n), z], box_R=np.repeat(s.box_R[None], n, axis=0),
             f_contact=np.where(t > 0.25, 10.0, 0.0))
    return d, sc


def decoded(path):
    """{topic: [(log_time, message)]}, protobuf messages decoded from the schemas the file carries."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
    pool, classes, out = descriptor_pool.DescriptorPool(), {}, {}
    with open(path, "rb") as f:
        r = make_reader(f)
        for schema, channel, message in r.iter_messages():
            if schema.encoding == "protobuf":
                if schema.name not in classes:
                    fds = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
                    for fd in fds.file:
                        try:
                            pool.Add(fd)
                        except TypeError:
                            pass                     # already in the pool (a file shared by two schemas)
                    classes[schema.name] = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))
                msg = classes[schema.name].FromString(message.data)
            else:
                msg = json.loads(message.data)
            out.setdefault(channel.topic, []).append((message.log_time, msg))
    return out


def test_the_mcap_holds_the_scene_and_every_frame(run, tmp_path):
    d, sc = run
    f = tmp_path / "scene.mcap"
    assert live.main([str(d), "--mcap", str(f), "--fps", "20"]) == 0
    msgs = decoded(f)
    assert set(msgs) == {"/scene", "/tf", "/force", "/contact_force"}
    assert len(msgs["/scene"]) == 1 and all(len(msgs[t]) == 10 for t in ("/tf", "/force", "/contact_force"))
    with np.load(d / "truth_algorithm_1.npz") as z:
        truth = {k: z[k] for k in z.files}
    idx = live.frame_indices(truth, 20.0)
    # the bodies: each mesh's triangles, as the model has them
    view = replay.Renderer(sc, render=False)
    m = view.model
    scene = msgs["/scene"][0][1]
    by_frame = {e.frame_id: e for e in scene.entities}
    assert "box" in by_frame and len(by_frame["box"].cubes) == 1
    assert np.allclose([by_frame["box"].cubes[0].size.x, by_frame["box"].cubes[0].size.y, by_frame["box"].cubes[0].size.z],
                       2 * m.geom_size[[g for g in live._drawn(m) if m.body(int(m.geom_bodyid[g])).name == "box"][0]])
    meshes = [g for g in live._drawn(m) if int(m.geom_type[g]) == live.MESH]
    assert len(meshes) > 10
    assert sum(len(tl.indices) for e in scene.entities for tl in e.triangles) == \
        3 * sum(int(m.mesh_facenum[m.geom_dataid[g]]) for g in meshes)
    for k, (log_ns, tf) in enumerate(msgs["/tf"]):
        i = idx[k]
        assert log_ns == int(round(truth["t"][i] * 1e9))
        box = next(x for x in tf.transforms if x.child_frame_id == "box")
        assert box.parent_frame_id == "world"
        assert np.allclose([box.translation.x, box.translation.y, box.translation.z], truth["box_p"][i], atol=1e-9)
        assert {x.child_frame_id for x in tf.transforms} == set(by_frame) - {"world"}
    for k, (_, fu) in enumerate(msgs["/force"]):
        i = idx[k]
        arrows = fu.entities[0].arrows
        if truth["f_contact"][i] > 0:
            assert len(arrows) == 1
            assert arrows[0].shaft_length + arrows[0].head_length == pytest.approx(truth["f_contact"][i] * 0.02)
        else:
            assert len(arrows) == 0
        assert msgs["/contact_force"][k][1] == {"t": float(truth["t"][i]), "f_contact": float(truth["f_contact"][i])}


def test_a_client_of_the_websocket_receives_the_frames(run):
    """The Foxglove WebSocket protocol (subprotocol foxglove.sdk.v1): serverInfo, advertise, subscribe, then
    binary message data (opcode 1, subscription id, log time, payload)."""
    import websockets
    d, sc = run
    with np.load(d / "truth_algorithm_1.npz") as z:
        truth = {k: z[k] for k in z.files}
    view = replay.Renderer(sc, render=False)
    s = live.Scene(view)
    idx = live.frame_indices(truth, 20.0)
    port, got, errors, done = [], [], [], threading.Event()

    async def client(p):
        async with websockets.connect(f"ws://127.0.0.1:{p}", subprotocols=["foxglove.sdk.v1"]) as ws:
            chans = {}
            while "/contact_force" not in chans:
                m = json.loads(await asyncio.wait_for(ws.recv(), 20))
                if m["op"] == "advertise":
                    chans.update({c["topic"]: c["id"] for c in m["channels"]})
            await ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 7, "channelId": chans["/contact_force"]}]}))
            while len(got) < 3:
                m = await asyncio.wait_for(ws.recv(), 20)
                if isinstance(m, bytes) and m[0] == 1:
                    sub, = struct.unpack_from("<I", m, 1)
                    assert sub == 7
                    got.append(json.loads(m[13:]))
        done.set()

    def run_client(p):
        try:
            asyncio.run(client(p))
        except Exception as e:                  # the test fails with it, the server stops
            errors.append(repr(e))
        finally:
            done.set()

    def ready(server):
        port.append(server.port)
        threading.Thread(target=run_client, args=(server.port,), daemon=True).start()
    import time
    t0 = time.monotonic()
    sent = live.serve(s, truth, idx, 0, 0.5, loop=True, ready=ready,
                      stop=lambda: done.is_set() or time.monotonic() - t0 > 60)
    assert not errors, errors
    assert port and port[0] > 0 and len(got) >= 3 and sent >= 3
    ts = truth["t"][idx]
    for g in got:                               # each a frame of the truth: its time, its force
        i = idx[int(np.argmin(np.abs(ts - g["t"])))]
        assert g == {"t": float(truth["t"][i]), "f_contact": float(truth["f_contact"][i])}


def test_no_frame_in_the_window_is_an_error(run, tmp_path, capsys):
    d, _ = run
    assert live.main([str(d), "--mcap", str(tmp_path / "x.mcap"), "--from", "5", "--to", "6"]) == 2
    assert "no frame" in capsys.readouterr().err and not (tmp_path / "x.mcap").exists()
    assert live.main([str(tmp_path / "nothing")]) == 2                  # no run there: said, nothing served
