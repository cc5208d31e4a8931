"""A 3-D replay of a dual-FR3 run: the cell's ground truth rendered by MuJoCo's offscreen renderer.

    dualarm-vdc replay [RUN] [--algorithm N] [--out F.gif] [--fps F] [--from S] [--to S] [--size WxH]
    dualarm-vdc replay RUN --still T --out F.png           # one frame at T seconds

RUN (default runs/dual_fr3) is a `make franka` output directory; its `truth_algorithm_N.npz` is the cell's
ground truth of every physics step (joints, the box's pose, the contact force). The replay rebuilds the cell's
MJCF (the FR3s of franky-sim with their meshes, the box, the table) from the run's scenario, sets each frame's
joints and box pose from the truth and renders it: the box, the table, both arms, the contact force as a red
arrow up from the front edge of the box's bottom face (2 cm per N) and an inset with the time and the contact force. Frames
are taken every 1/fps seconds of the run's time (the nearest physics step); the clip
is an animated GIF (Pillow), the still a PNG. Without a display MuJoCo renders through EGL (unless MUJOCO_GL names
another backend), so no display is needed.
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import sys

import numpy as np

from ..core import paths
from ..model import scenario

ARROW_M_PER_N = 0.02         # the contact force's arrow: 2 cm per N
BOX_RGB = (0.8, 0.6, 0.3)     # the box's colour in the cell's MJCF (scene.Scene)


def _use_gl_backend() -> None:
    """MuJoCo picks its GL backend when it is first imported (MUJOCO_GL); in a process that imported it
    before (franky-sim does), without MUJOCO_GL and without a display, that is GLFW, which cannot open a
    context. The renderer's context class is then EGL's (headless), unless MUJOCO_GL names one."""
    from mujoco.rendering.classic import gl_context
    want = os.environ.get("MUJOCO_GL", "").lower()
    if want in ("", "egl") and not os.environ.get("DISPLAY"):
        from mujoco.egl import GLContext
        gl_context.GLContext = GLContext


class Renderer:
    """The cell's model and an offscreen renderer; frame(q, box_p, box_R, f_contact, text) -> (H, W, 3) uint8."""

    def __init__(self, sc: dict, width: int = 480, height: int = 360):
        import mujoco
        _use_gl_backend()
        import xml.etree.ElementTree as ET
        from franky_sim.mujoco_simulator import MujocoSimulator
        from . import scene as S
        setup = S.cell_setup(sc)
        sim = MujocoSimulator(enable_visualization=False, gravity=tuple(sc["plant"]["gravity"]))
        S.Scene(sc, setup, sim)                    # adds the arms, the box and the table to the MJCF
        ET.SubElement(sim.worldbody, "light", pos="0 -1.5 2.5", dir="0 0.5 -1", diffuse="0.8 0.8 0.8")
        vis = sim.scene.find("visual")
        if vis is None:
            vis = ET.SubElement(sim.scene, "visual")
        for tag, attrs in (("global", {"offwidth": str(width), "offheight": str(height)}),
                           ("headlight", {"ambient": "0.35 0.35 0.35", "diffuse": "0.6 0.6 0.6",
                                          "specular": "0.1 0.1 0.1"})):
            el = vis.find(tag)
            (el if el is not None else ET.SubElement(vis, tag)).attrib.update(attrs)
        self.model = mujoco.MjModel.from_xml_string(ET.tostring(sim.scene, encoding="unicode"))
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.joints = [[m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"robot{k}_fr3_joint{j}")]
                        for j in range(1, 8)] for k in range(2)]
        box = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "box")
        self.box_qpos = m.jnt_qposadr[m.body_jntadr[box]]
        self.half_w, self.half_h = float(setup.box_size[1]) / 2, float(setup.box_size[2]) / 2
        self.renderer = mujoco.Renderer(m, height, width)
        self.cam = mujoco.MjvCamera()
        self.cam.lookat[:] = setup.box_p - np.array([0.0, 0.0, 0.15])
        self.cam.distance, self.cam.azimuth, self.cam.elevation = 2.1, -65.0, -18.0
        self.opt = mujoco.MjvOption()

    def frame(self, q, box_p, box_R, f_contact: float, text: str = "") -> np.ndarray:
        import mujoco
        d = self.data
        for k in range(2):
            d.qpos[self.joints[k]] = q[k]
        d.qpos[self.box_qpos:self.box_qpos + 3] = box_p
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, np.ascontiguousarray(box_R, float).ravel())
        d.qpos[self.box_qpos + 3:self.box_qpos + 7] = quat
        mujoco.mj_kinematics(self.model, d)
        r = self.renderer
        r.update_scene(d, camera=self.cam, scene_option=self.opt)
        if f_contact > 0.0 and r.scene.ngeom < r.scene.maxgeom:
            # the table's force on the box, upwards from the front edge of its bottom face (in front of the
            # box as the camera sees it, so that the box does not hide it)
            a = np.asarray(box_p) + np.asarray(box_R) @ np.array([0.0, self.half_w + 0.03, -self.half_h])
            g = r.scene.geoms[r.scene.ngeom]
            mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_ARROW, np.zeros(3), np.zeros(3), np.zeros(9),
                                np.array([0.9, 0.1, 0.1, 1.0], np.float32))
            # MuJoCo draws an arrow geom about half as long as the connector's two points are apart (measured:
            # 0.47 m for points 1 m apart), so the points are twice the arrow's length apart
            L = f_contact * ARROW_M_PER_N
            mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_ARROW, 0.015, a, a + np.array([0.0, 0.0, 2.0 * L]))
            g.emission = 0.7                              # bright whatever the light
            r.scene.ngeom += 1
        img = r.render().copy()
        if text:
            from PIL import Image, ImageDraw
            im = Image.fromarray(img)
            ImageDraw.Draw(im).multiline_text((8, 6), text, fill=(255, 255, 255), spacing=3)
            img = np.asarray(im)
        return img


def _scenario(run: pathlib.Path, scenario, sets) -> dict:
    """The run's scenario: --scenario / --set when given, else what the run's link.json names, else
    dual_fr3.toml."""
    from ..model import spatial_run
    from . import cell
    doc = json.loads((run / "link.json").read_text()) if (run / "link.json").is_file() else {}
    if scenario is None and isinstance(doc.get("scenario"), dict):
        path = pathlib.Path(doc["scenario"]["path"])
        return spatial_run.load(path if path.is_absolute() else paths.ROOT / path,
                                list(doc["scenario"].get("sets", [])) + list(sets))
    return spatial_run.load(scenario or cell.DUAL_FR3, sets)


def frames(truth: dict, times):
    """(index of the nearest physics step, inset text) for each time [s] of the truth's clock."""
    t = np.asarray(truth["t"], float)
    for T in times:
        i = int(np.clip(np.searchsorted(t, T), 0, len(t) - 1))
        yield i, f"t = {t[i]:5.2f} s\ncontact force {float(truth['f_contact'][i]):6.1f} N"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="dualarm-vdc replay", description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="\n\n".join(__doc__.split("\n\n")[2:]))
    ap.add_argument("run", nargs="?", type=pathlib.Path, default=paths.RUNS / "dual_fr3",
                    help="a `make franka` output directory (default runs/dual_fr3)")
    ap.add_argument("--algorithm", type=int, default=1, help="which algorithm's truth (truth_algorithm_N.npz)")
    ap.add_argument("--out", type=pathlib.Path, help="the clip (.gif) or, with --still, the frame (.png); "
                    "default RUN/replay_algorithm_N.gif")
    ap.add_argument("--fps", type=float, default=10.0, help="frames per second of the run's time")
    ap.add_argument("--from", dest="t0", type=float, default=0.0, help="start [s of the cell's clock]")
    ap.add_argument("--to", dest="t1", type=float, default=None, help="end [s] (default: the truth's end)")
    ap.add_argument("--speed", type=float, default=1.0, help="playback speed of the clip (1: real time)")
    ap.add_argument("--size", default="480x360", help="frame size WxH [pixels]")
    ap.add_argument("--scenario", default=None, help="the run's scenario (default: what RUN/link.json names, "
                    "else host/scenarios/dual_fr3.toml)")
    scenario.add_set_option(ap)
    ap.add_argument("--still", type=float, default=None, help="render the one frame at this time [s] as a PNG")
    a = ap.parse_args(argv)
    truth_path = a.run / f"truth_algorithm_{a.algorithm}.npz"
    if not truth_path.is_file():
        print(f"error: {truth_path}: no such file (run `make franka` first, or give its output directory)",
              file=sys.stderr)
        return 2
    try:
        w, h = (int(v) for v in a.size.lower().split("x"))
    except ValueError:
        print(f"error: --size {a.size}: want WxH, e.g. 480x360", file=sys.stderr)
        return 2
    with np.load(truth_path) as z:
        truth = {k: z[k] for k in ("t", "q", "box_p", "box_R", "f_contact")}
    try:
        sc = _scenario(a.run, a.scenario, a.sets)
    except Exception as e:                    # a scenario that does not load: say why, render nothing
        print(f"error: the scenario: {e}", file=sys.stderr)
        return 2
    R = Renderer(sc, w, h)
    t_end = float(truth["t"][-1]) if a.t1 is None else a.t1
    if a.still is not None:
        times = [a.still]
    else:
        times = np.arange(a.t0, t_end + 1e-9, 1.0 / a.fps)
    imgs = [R.frame(truth["q"][i], truth["box_p"][i], truth["box_R"][i], float(truth["f_contact"][i]), text)
            for i, text in frames(truth, times)]
    from PIL import Image
    if a.still is not None:
        out = a.out or a.run / f"replay_algorithm_{a.algorithm}_{a.still:g}s.png"
        out.parent.mkdir(parents=True, exist_ok=True)
        Image.fromarray(imgs[0]).save(out)
    else:
        out = a.out or a.run / f"replay_algorithm_{a.algorithm}.gif"
        out.parent.mkdir(parents=True, exist_ok=True)
        pil = [Image.fromarray(i).quantize(colors=255, method=Image.Quantize.FASTOCTREE) for i in imgs]
        pil[0].save(out, save_all=True, append_images=pil[1:], duration=int(round(1000 / (a.fps * a.speed))),
                    loop=0, optimize=True)
    print(f"wrote {out}: {len(imgs)} frame(s) of {w}x{h} from {truth_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
