"""A 3-D replay of a dual-FR3 or a dual-Panda run, rendered by MuJoCo's offscreen renderer.

    dualarm-vdc replay [RUN] [--algorithm N] [--out F.gif] [--fps F] [--from S] [--to S] [--size WxH]
    dualarm-vdc replay RUN --still T --out F.png           # one frame at T seconds

RUN (default runs/dual_fr3) is a `make franka` output directory, whose `truth_algorithm_N.npz` is the cell's
ground truth of every physics step (joints, the box's pose, the contact force), or a dual-Panda run's
(`make run ARGS="--scenario host/scenarios/dual_panda.toml"`, runs/dual_panda), whose `algorithm_N.npz` holds the
same of every cycle. The replay builds the model from the run's scenario (the cell's MJCF with franky-sim's FR3
meshes; the Pandas' collision meshes placed by Pinocchio), sets each frame's joints and box pose from the truth
and renders it: the box, the table, both arms, the contact force as a red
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


def _visual(root, width: int, height: int) -> None:
    """The offscreen buffer's size and a brighter headlight in an MJCF's <visual>."""
    import xml.etree.ElementTree as ET
    vis = root.find("visual")
    if vis is None:
        vis = ET.SubElement(root, "visual")
    for tag, attrs in (("global", {"offwidth": str(width), "offheight": str(height)}),
                       ("headlight", {"ambient": "0.35 0.35 0.35", "diffuse": "0.6 0.6 0.6", "specular": "0.1 0.1 0.1"})):
        el = vis.find(tag)
        (el if el is not None else ET.SubElement(vis, tag)).attrib.update(attrs)


class _View:
    """An offscreen renderer of a model holding the two arms, the box and the table, a camera on the box, and
    the contact force's arrow and the inset drawn on each frame. A subclass poses the model (pose)."""

    def _start(self, model, box_p, box_size, width: int, height: int, render: bool = True):
        import mujoco
        self.model, self.data = model, mujoco.MjData(model)
        self.half_w, self.half_h = float(box_size[1]) / 2, float(box_size[2]) / 2
        self.renderer = mujoco.Renderer(model, height, width) if render else None   # None: posed, not drawn
        self.cam = mujoco.MjvCamera()
        self.cam.lookat[:] = np.asarray(box_p) - np.array([0.0, 0.0, 0.15])
        self.cam.distance, self.cam.azimuth, self.cam.elevation = 2.1, -65.0, -18.0
        self.opt = mujoco.MjvOption()

    def frame(self, q, box_p, box_R, f_contact: float, text: str = "") -> np.ndarray:
        """(H, W, 3) uint8: the arms at q (2, 7), the box at (box_p, box_R), the contact force [N]."""
        import mujoco
        self.pose(np.asarray(q, float), np.asarray(box_p, float), np.asarray(box_R, float))
        r = self.renderer
        r.update_scene(self.data, camera=self.cam, scene_option=self.opt)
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


class Renderer(_View):
    """The dual-FR3 cell: its MJCF (franky-sim's FR3s with their meshes, the box, the table)."""

    def __init__(self, sc: dict, width: int = 480, height: int = 360, render: bool = True):
        import mujoco
        if render:
            _use_gl_backend()
        import xml.etree.ElementTree as ET
        from franky_sim.mujoco_simulator import MujocoSimulator
        from . import scene as S
        setup = S.cell_setup(sc)
        sim = MujocoSimulator(enable_visualization=False, gravity=tuple(sc["plant"]["gravity"]))
        S.Scene(sc, setup, sim)                    # adds the arms, the box and the table to the MJCF
        ET.SubElement(sim.worldbody, "light", pos="0 -1.5 2.5", dir="0 0.5 -1", diffuse="0.8 0.8 0.8")
        _visual(sim.scene, width, height)
        m = mujoco.MjModel.from_xml_string(ET.tostring(sim.scene, encoding="unicode"))
        self.joints = [[m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"robot{k}_fr3_joint{j}")]
                        for j in range(1, 8)] for k in range(2)]
        box = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "box")
        self.box_qpos = m.jnt_qposadr[m.body_jntadr[box]]
        self._start(m, setup.box_p, setup.box_size, width, height, render)

    def pose(self, q, box_p, box_R) -> None:
        import mujoco
        d = self.data
        for k in range(2):
            d.qpos[self.joints[k]] = q[k]
        d.qpos[self.box_qpos:self.box_qpos + 3] = box_p
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, np.ascontiguousarray(box_R, float).ravel())
        d.qpos[self.box_qpos + 3:self.box_qpos + 7] = quat
        mujoco.mj_kinematics(self.model, d)


class PandaRenderer(_View):
    """The dual-Panda scenario: each Panda's links as the collision meshes of example-robot-data's URDF
    (MuJoCo loads STL, not the visual meshes' COLLADA), placed by Pinocchio's forward kinematics of the URDF
    from the arm's base; the box and the table (environment.table_z) as in the plant. The arm model of the
    scenario ends at the flange (docs/spatial.md), so the hand is not drawn."""

    def __init__(self, sc: dict, width: int = 480, height: int = 360, render: bool = True):
        import mujoco
        import pinocchio as pin
        if render:
            _use_gl_backend()
        from ..model import panda, spatial_run
        s = spatial_run.setup(sc)
        urdf = panda.urdf_path()
        share = urdf.parents[3]
        self.pin_model, gm = pin.buildModelsFromUrdf(str(urdf), package_dirs=[str(share), str(share.parent)],
                                                     geometry_types=pin.GeometryType.COLLISION)
        self.pin_data = self.pin_model.createData()
        self.geoms = [g for g in gm.geometryObjects if g.name.startswith("panda_link") and g.meshPath.endswith(".stl")]
        self.gm, self.gd = gm, pin.GeometryData(gm)
        self.arm_q = [self.pin_model.getJointId(f"panda_joint{j}") for j in range(1, 8)]
        self.bases = [(np.asarray(arm.base_R, float), np.asarray(arm.base_p, float)) for arm in (s.arm_a, s.arm_b)]
        meshes = sorted({g.meshPath for g in self.geoms})
        assets = "".join(f'<mesh name="m{i}" file="{path}"/>' for i, path in enumerate(meshes))
        mesh_of = {path: f"m{i}" for i, path in enumerate(meshes)}
        bodies = "".join(
            f'<body name="{k}_{g.name}" mocap="true"><geom type="mesh" mesh="{mesh_of[g.meshPath]}" '
            f'rgba="0.92 0.92 0.92 1" contype="0" conaffinity="0"/></body>'
            for k in ("a", "b") for g in self.geoms)
        half = " ".join(repr(float(v) / 2) for v in s.box_size)
        top = float(sc["environment"]["table_z"])
        xml = f"""<mujoco model="dual-Panda replay">
  <visual><global offwidth="{width}" offheight="{height}"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.6 0.6 0.6" specular="0.1 0.1 0.1"/></visual>
  <asset>{assets}
    <texture name="grid" type="2d" builtin="checker" rgb1="0.2 0.3 0.4" rgb2="0.1 0.15 0.2" width="512" height="512"/>
    <material name="grid" texture="grid" texrepeat="8 8"/></asset>
  <worldbody>
    <light pos="0 -1.5 2.5" dir="0 0.5 -1" diffuse="0.8 0.8 0.8"/>
    <geom name="floor" type="plane" size="4 4 0.1" material="grid" contype="0" conaffinity="0"/>
    <geom name="table" type="box" pos="0 0 {top - 0.02}" size="0.4 0.4 0.02" rgba="0.5 0.5 0.5 0.5" contype="0" conaffinity="0"/>
    <body name="box" mocap="true"><geom type="box" size="{half}" rgba="0.8 0.6 0.3 1" contype="0" conaffinity="0"/></body>
    {bodies}
  </worldbody>
</mujoco>"""
        m = mujoco.MjModel.from_xml_string(xml)
        self.mocap = {name: m.body_mocapid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)]
                      for name in ["box"] + [f"{k}_{g.name}" for k in ("a", "b") for g in self.geoms]}
        self._start(m, s.box_p, s.box_size, width, height, render)

    def _place(self, name: str, R, p) -> None:
        import mujoco
        i = self.mocap[name]
        self.data.mocap_pos[i] = p
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, np.ascontiguousarray(R, float).ravel())
        self.data.mocap_quat[i] = quat

    def pose(self, q, box_p, box_R) -> None:
        import mujoco
        import pinocchio as pin
        for k, tag in enumerate(("a", "b")):
            qf = pin.neutral(self.pin_model)
            for j, jid in enumerate(self.arm_q):
                qf[self.pin_model.joints[jid].idx_q] = q[k][j]
            pin.forwardKinematics(self.pin_model, self.pin_data, qf)
            pin.updateGeometryPlacements(self.pin_model, self.pin_data, self.gm, self.gd)
            Rb, pb = self.bases[k]
            for g in self.geoms:
                M = self.gd.oMg[self.gm.getGeometryId(g.name)]
                self._place(f"{tag}_{g.name}", Rb @ M.rotation, Rb @ M.translation + pb)
        self._place("box", box_R, box_p)
        mujoco.mj_kinematics(self.model, self.data)


def _scenario(run: pathlib.Path, scenario, sets, panda: bool) -> dict:
    """The run's scenario: --scenario / --set when given, else what the run names (a dual-FR3 run's
    link.json, a dual-Panda run's metrics.json), else dual_fr3.toml or dual_panda.toml."""
    from ..model import spatial_run
    from . import cell
    if scenario is not None:
        return spatial_run.load(scenario, sets)
    if panda:
        doc = json.loads((run / "metrics.json").read_text()) if (run / "metrics.json").is_file() else {}
        about = doc.get("_about", {})
        named = {"path": about["scenario"], "sets": about.get("overrides", [])} if "scenario" in about else None
    else:
        doc = json.loads((run / "link.json").read_text()) if (run / "link.json").is_file() else {}
        named = doc.get("scenario") if isinstance(doc.get("scenario"), dict) else None
    if named is not None:
        path = pathlib.Path(named["path"])
        return spatial_run.load(path if path.is_absolute() else paths.ROOT / path, list(named.get("sets", [])) + list(sets))
    return spatial_run.load(spatial_run.DUAL_PANDA if panda else cell.DUAL_FR3, sets)


class RunError(ValueError):
    pass


TRUTH_KEYS = ("t", "q", "box_p", "box_R", "f_contact")


def load_run(run: pathlib.Path, algorithm: int, scenario=None, sets=()) -> tuple[dict, dict, bool, pathlib.Path]:
    """(the truth {t, q, box_p, box_R, f_contact}, the scenario, whether it is a dual-Panda run, the file) of a
    dual-FR3 run (truth_algorithm_N.npz) or a dual-Panda run (algorithm_N.npz); RunError says what is wrong."""
    truth_path = run / f"truth_algorithm_{algorithm}.npz"        # a dual-FR3 run: the cell's truth
    panda = not truth_path.is_file() and (run / f"algorithm_{algorithm}.npz").is_file()
    if panda:
        truth_path = run / f"algorithm_{algorithm}.npz"           # a dual-Panda run: its record
    elif not truth_path.is_file():
        raise RunError(f"{run}: neither truth_algorithm_{algorithm}.npz (make franka) nor "
                       f"algorithm_{algorithm}.npz (the dual-Panda run) is there")
    with np.load(truth_path) as z:
        if not set(TRUTH_KEYS) <= set(z.files):
            raise RunError(f"{truth_path}: not a run's truth or record ({', '.join(TRUTH_KEYS)})")
        truth = {k: z[k] for k in TRUTH_KEYS}
    try:
        sc = _scenario(run, scenario, sets, panda)
    except Exception as e:                    # a scenario that does not load: say why
        raise RunError(f"the scenario: {e}") from e
    return truth, sc, panda, truth_path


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
    try:
        w, h = (int(v) for v in a.size.lower().split("x"))
    except ValueError:
        print(f"error: --size {a.size}: want WxH, e.g. 480x360", file=sys.stderr)
        return 2
    try:
        truth, sc, panda, truth_path = load_run(a.run, a.algorithm, a.scenario, a.sets)
    except RunError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    R = PandaRenderer(sc, w, h) if panda else Renderer(sc, w, h)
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
