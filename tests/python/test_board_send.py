"""`dualarm-vdc board-send` (target.can_params): a signed set to a board over a python-can interface, in the
DBC's frames. On python-can's virtual bus the frames are the board's format (the same bytes as the slcan
lines of the PIL cases); against the Cortex-M4F image in QEMU, through python-can's own slcan interface on
the image's UART, the board refuses a set under another key and one with a parameter out of its range
(named from the host's table), then accepts the right one and refuses its replay."""
import can

from dualarm_vdc.target import board, can_params, pil


def _four_answers(channel, good: bytes, bad: bytes, key: bytes, timeout: float) -> tuple:
    """Over python-can's slcan interface on channel: the good set under another key, the bad set, the good set,
    and the good set again (a replay); the four answers."""
    bus = can.Bus(interface="slcan", channel=str(channel), tty_baudrate=115200)
    try:
        return tuple(can_params.send(bus, board.sign(data, k, 5), timeout=timeout)
                     for data, k in ((good, bytes(32)), (bad, key), (good, key), (good, key)))
    finally:
        bus.shutdown()


def test_the_frames_are_the_boards_format():
    key = bytes(range(32))
    signed = board.sign(b"\x11" * 50, key, 4)
    req, body = can_params.frames(can_params.database(), signed)
    lines = "".join(board.frame(m.arbitration_id, bytes(m.data)) for m in req + body)
    assert lines == board.maint_line(True) + board.set_lines(signed)


def test_a_board_on_the_virtual_bus_answers_through_the_dbc():
    """A responder on another node of the virtual bus plays the board: it grants maintenance, collects the
    chunks and refuses the set with a reason naming parameter #67; the sender decodes and names it."""
    db = can_params.database()
    chan = "board-send-test"
    host = can.Bus(interface="virtual", channel=chan, receive_own_messages=False)
    node = can.Bus(interface="virtual", channel=chan, receive_own_messages=False)
    ack, txt = db.get_message_by_name("PARAM_ACK"), db.get_message_by_name("PARAM_MSG")
    import threading
    got = []

    def board_node():
        while True:
            m = node.recv(timeout=5)
            if m is None:
                return
            got.append(m)
            if m.arbitration_id == board.ID_PARAM_MAINT:
                node.send(can.Message(arbitration_id=ack.frame_id, data=ack.encode({"Code": 7, "Detail": 0}),
                                      is_extended_id=False))
            elif m.arbitration_id == board.ID_PARAM_END:
                node.send(can.Message(arbitration_id=ack.frame_id, data=ack.encode({"Code": 3, "Detail": -34}),
                                      is_extended_id=False))
                reason = b"the configuration is refused: parameter #67\0"
                for k in range(0, len(reason), 8):
                    node.send(can.Message(arbitration_id=txt.frame_id, is_extended_id=False,
                                          data=txt.encode({"Text": int.from_bytes(reason[k:k + 8].ljust(8, b"\0"), "little")})))
                return
    th = threading.Thread(target=board_node)
    th.start()
    signed = board.sign(b"\x22" * 40, bytes(32), 2)
    res = can_params.send(host, signed, timeout=5)
    th.join()
    host.shutdown()
    node.shutdown()
    assert res["maintenance"]["code"] == 7
    assert res["set"]["code"] == 3 and "safety.qd_limit" in res["set"]["message"]
    data = b"".join(bytes(m.data)[2:8] for m in got if m.arbitration_id == board.ID_PARAM_DATA)
    assert data[:len(signed)] == signed                                  # every chunk arrived, in order


def test_the_image_over_python_cans_slcan(tmp_path):
    image, key = pil.provisioned("cortex-m4", tmp_path)
    good = pil.params_file(tmp_path / "good.bin")
    bad = pil.params_file(tmp_path / "bad.bin", ["safety.qd_limit=-1.0"])
    q = pil.Qemu("cortex-m4", image, tmp_path)
    try:
        q.wait_for("PIL ready")
        wrong, out_of_range, ok, replay = _four_answers(q.ptys["a"], good, bad, key, 30)
    finally:
        q.stop()
    assert wrong["maintenance"]["code"] == 7 and wrong["set"]["code"] == 5                # bad tag
    assert out_of_range["set"]["code"] == 3
    assert "safety.qd_limit" in out_of_range["set"]["message"], out_of_range              # named by the host
    assert ok["set"]["code"] == 0, ok
    assert replay["set"]["code"] == 6                                                      # not newer


def _controller(tmp_path, *args):
    """The POSIX controller taking its parameter set over CAN (--device-key), its stderr in a file; it runs
    until killed."""
    import subprocess
    from dualarm_vdc.core.paths import ROOT
    err = open(tmp_path / "ctrl.err", "a")
    p = subprocess.Popen([str(ROOT / "build" / "host" / "vdc_ctrl_app"), "--transport", "can", "--can-link",
                          str(tmp_path / "can"), *args], stderr=err, stdout=err)
    err.close()
    return p


def _wait_for(path, text=None, timeout=10.0):
    import time
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if path.exists() and (text is None or text in path.read_text()):
            return
        time.sleep(0.02)
    raise AssertionError(f"{path}: no {text!r} within {timeout} s: {path.read_text() if path.exists() else ''}")


def test_the_posix_controller_takes_its_set_over_can_and_keeps_it(tmp_path):
    """vdc_ctrl_app --device-key: the sender, over python-can's slcan interface on the controller's bus a,
    gets the board's answers (another key, a parameter out of range named, the set, its replay). The accepted
    set is kept (--param-store); the process is then killed, and started again without any parameters it runs
    the kept set: a lockstep run over CAN against it gives, cycle for cycle, the commands of a run of the same
    set given by file."""
    import numpy as np
    import signal
    from dualarm_vdc.core import logs
    key = bytes(range(7, 39))
    kf = tmp_path / "device.key"
    kf.write_bytes(key)
    good = pil.params_file(tmp_path / "good.bin")
    bad = pil.params_file(tmp_path / "bad.bin", ["safety.qd_limit=-1.0"])
    (tmp_path / "can").mkdir()
    store = tmp_path / "params.store"
    err = tmp_path / "ctrl.err"
    ctrl = _controller(tmp_path, "--device-key", str(kf), "--param-store", str(store))
    try:
        _wait_for(err, "waiting for a parameter set")
        _wait_for(tmp_path / "can" / "can0")
        wrong, out_of_range, ok, replay = _four_answers(tmp_path / "can" / "can0", good, bad, key, 10)
    finally:
        ctrl.send_signal(signal.SIGKILL)   # a reset: no clean exit
        ctrl.wait()
    assert wrong["maintenance"]["code"] == 7 and wrong["set"]["code"] == 5, wrong
    assert out_of_range["set"]["code"] == 3 and "safety.qd_limit" in out_of_range["set"]["message"], out_of_range
    assert ok["set"]["code"] == 0, ok
    assert replay["set"]["code"] == 6, replay
    assert store.read_bytes() == board.sign(good, key, 5)          # the accepted set, whole

    ctrl = _controller(tmp_path, "--device-key", str(kf), "--param-store", str(store))
    try:
        _wait_for(err, f"{store}: parameter set version 5 runs")
        _wait_for(tmp_path / "can" / "can1")
        pil.hil_can(tmp_path / "kept", 1500, [], f"{tmp_path / 'can' / 'can0'},{tmp_path / 'can' / 'can1'}")
    finally:
        ctrl.send_signal(signal.SIGTERM)
        ctrl.wait(timeout=10)
    pil.hil_can(tmp_path / "file", 1500, [], None)
    A = logs.read(tmp_path / "kept" / "algorithm_1.lcmlog", channels=["COMMAND"])["COMMAND"]
    B = logs.read(tmp_path / "file" / "algorithm_1.lcmlog", channels=["COMMAND"])["COMMAND"]
    _, ia = np.unique(A["cycle"], return_index=True)
    _, ib = np.unique(B["cycle"], return_index=True)
    assert len(ia) == len(ib) == 1500
    assert np.array_equal(A["tau"][ia], B["tau"][ib]) and np.all(A["status"][ia] == 0)
    assert np.abs(A["tau"][ia]).max() > 1.0                        # the law ran: the arms carry the box
