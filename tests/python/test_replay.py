"""The 3-D replay (franka.replay): frames of the cell's model rendered offscreen are not blank, show the box
and both arms where the truth puts them, and the contact force's arrow exactly when there is a contact force;
the command writes a clip with a frame per 1/fps of the truth and a still."""
import numpy as np
import pytest
from PIL import Image

from dualarm_vdc.franka import cell, replay
from dualarm_vdc.franka import scene as S
from dualarm_vdc.model import spatial_run


@pytest.fixture(scope="module")
def world():
    sc = spatial_run.load(cell.DUAL_FR3, [])
    return sc, S.cell_setup(sc), replay.Renderer(sc, 320, 240)


def masks(img):
    r, g, b = (img[..., i].astype(int) for i in range(3))
    box = (r > 90) & (r - b > 45) & (g - b > 15) & (r > g)          # the box's (0.8, 0.6, 0.3), lit
    red = (r > 120) & (g < 50) & (b < 50)          # the arrow's (0.9, 0.1, 0.1), and the FR3's own red parts
    return box, red


def test_a_frame_shows_the_box_and_the_force_arrow_only_with_a_force(world):
    sc, s, R = world
    with_force = R.frame(s.q0, s.box_p, s.box_R, 30.0, "t = 1.00 s")
    without = R.frame(s.q0, s.box_p, s.box_R, 0.0)
    assert with_force.shape == (240, 320, 3) and with_force.std() > 10            # not blank
    box, red = masks(with_force)
    box0, red0 = masks(without)
    assert box.sum() > 300 and box0.sum() > 300
    arrow = red & ~red0                                                           # what the force adds
    assert arrow.sum() > 30 and (red0 & ~red).sum() < 0.5 * red0.sum()
    # the arrow rises from the box's bottom: its lowest pixel is below the box's middle in the image
    assert np.nonzero(arrow)[0].max() > np.nonzero(box)[0].mean()
    # the arrow's length goes with the force: its pixels' height at 20 N is about twice that at 10 N
    def arrow_rows(f):
        add = masks(R.frame(s.q0, s.box_p, s.box_R, f))[1] & ~red0
        rows = np.nonzero(add)[0]
        return rows.max() - rows.min() + 1
    assert 1.6 < arrow_rows(20.0) / arrow_rows(10.0) < 2.4
    # the frame follows the truth: the box moved 10 cm to the side moves its pixels
    moved = R.frame(s.q0, s.box_p + np.array([0.0, 0.1, 0.0]), s.box_R, 0.0)
    assert abs(np.nonzero(masks(moved)[0])[1].mean() - np.nonzero(box0)[1].mean()) > 5


def test_the_command_writes_a_clip_and_a_still(world, tmp_path):
    sc, s, _ = world
    n = 500                                                         # 0.5 s of physics steps
    t = np.arange(n) * 1e-3
    z = np.linspace(0.0, -0.05, n)
    np.savez(tmp_path / "truth_algorithm_1.npz", t=t, q=np.repeat(s.q0[None], n, axis=0),
             box_p=s.box_p + np.c_[np.zeros(n), np.zeros(n), z], box_R=np.repeat(s.box_R[None], n, axis=0),
             f_contact=np.where(t > 0.25, 10.0, 0.0))
    assert replay.main([str(tmp_path), "--fps", "20", "--size", "160x120"]) == 0
    gif = Image.open(tmp_path / "replay_algorithm_1.gif")
    assert gif.n_frames == 10 and gif.size == (160, 120)        # t = 0, 0.05, ..., 0.45 s
    stills = []
    for t_s in (0.1, 0.4):                                           # before the contact force, and in it
        assert replay.main([str(tmp_path), "--still", str(t_s), "--out", str(tmp_path / f"{t_s}.png")]) == 0
        stills.append(np.asarray(Image.open(tmp_path / f"{t_s}.png").convert("RGB")))
    assert stills[1].shape == (360, 480, 3)
    assert masks(stills[1])[1].sum() > masks(stills[0])[1].sum() + 30     # the arrow
    assert replay.main([str(tmp_path / "nothing")]) == 2
    assert replay.main([str(tmp_path), "--size", "big"]) == 2


def test_the_dual_panda_run_replays_with_the_pandas_meshes(tmp_path):
    """A dual-Panda record (algorithm_N.npz) renders with the Pandas' collision meshes placed by Pinocchio:
    the box and the arrow as above, and an arm that moves in the record moves in the frame."""
    from dualarm_vdc.model import spatial_run as sr
    sc = sr.load(sr.DUAL_PANDA, [])
    s = sr.setup(sc)
    R = replay.PandaRenderer(sc, 320, 240)
    q = np.array([s.q_a, s.q_b])
    base = R.frame(q, s.box_p, s.box_R, 0.0)
    box, red0 = masks(base)
    assert base.std() > 10 and box.sum() > 300
    assert (masks(R.frame(q, s.box_p, s.box_R, 20.0))[1] & ~red0).sum() > 30
    q2 = q.copy()
    q2[0, 0] += 0.4                                                  # arm a's first joint
    moved = R.frame(q2, s.box_p, s.box_R, 0.0)
    changed = np.abs(moved.astype(int) - base.astype(int)).sum(axis=2) > 60
    assert changed.sum() > 500
    n = 200
    np.savez(tmp_path / "algorithm_1.npz", t=np.arange(n) * 1e-3, q=np.repeat(q[None], n, axis=0),
             box_p=np.repeat(s.box_p[None], n, axis=0), box_R=np.repeat(s.box_R[None], n, axis=0),
             f_contact=np.full(n, 5.0))
    assert replay.main([str(tmp_path), "--fps", "20", "--size", "160x120"]) == 0
    assert Image.open(tmp_path / "replay_algorithm_1.gif").n_frames == 4
