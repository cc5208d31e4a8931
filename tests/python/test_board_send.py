"""`dualarm-vdc board-send` (target.can_params): a signed set to a board over a python-can interface, in the
DBC's frames. On python-can's virtual bus the frames are the board's format (the same bytes as the slcan
lines of the PIL cases); against the Cortex-M4F image in QEMU, through python-can's own slcan interface on
the image's UART, the board refuses a set under another key and one with a parameter out of its range
(named from the host's table), then accepts the right one and refuses its replay."""
import can

from dualarm_vdc.target import board, can_params, pil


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
        bus = can.Bus(interface="slcan", channel=q.ptys["a"], tty_baudrate=115200)
        try:
            wrong = can_params.send(bus, board.sign(good, bytes(32), 5), timeout=30)
            out_of_range = can_params.send(bus, board.sign(bad, key, 5), timeout=30)
            ok = can_params.send(bus, board.sign(good, key, 5), timeout=30)
            replay = can_params.send(bus, board.sign(good, key, 5), timeout=30)
        finally:
            bus.shutdown()
    finally:
        q.stop()
    assert wrong["maintenance"]["code"] == 7 and wrong["set"]["code"] == 5                # bad tag
    assert out_of_range["set"]["code"] == 3
    assert "safety.qd_limit" in out_of_range["set"]["message"], out_of_range              # named by the host
    assert ok["set"]["code"] == 0, ok
    assert replay["set"]["code"] == 6                                                      # not newer
