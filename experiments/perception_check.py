"""The vision system against the true scene (paper 4.2): LOLA stands (or walks with
``--walk``) before the scenario's obstacles and platforms, known only through its head
camera; each frame's environment model is compared with the scenario's geometry.

    python experiments/perception_check.py
    python experiments/perception_check.py --walk --report r.json --plots out/
    python experiments/perception_check.py --scenario diagrams/walk_among_obstacles.yaml

Per frame (lola.evaluation.perception): each seen obstacle's coverage (the share of its
camera-facing points, back-projected from the plant's true camera pose, inside the
detected SSVs), the volume overhead, the obstacles missed and the false ones, each
platform's surface corner errors; a moving box's track id and lag. Printed, and in the
report: those per frame and summarized, ``detected_obstacles`` and ``detected_surfaces``
of the last frame (W), ``timing_ms`` (``pipeline`` and ``render``, avg / max),
``frames`` and ``camera`` of the last frame. ``--plots`` draws the last depth image, the
cloud seen from above with the detected and the true outlines, and the coverage per frame;
Meshcat shows the cloud and the detected SSV boxes live.
"""

from __future__ import annotations

import argparse
import logging
import math
from pathlib import Path
import sys

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from lola.diagram import build_walk_diagram
from lola.evaluation.perception import MAX_INCIDENCE_DEG, evaluate_frame, true_objects
from lola.experiment import (
    add_common_arguments, clean_exits, linger, meshcat_for, start_simulator, write_json)
from lola.perception.camera import HEAD_BODY, X_HC_camera
from lola.perception.depth_cloud import depth_to_points_W
from lola.scenario import load_scenario
from lola.systems.timing import TIMING
from lola.world.obstacle_motion import center_at

REPO = Path(__file__).resolve().parent.parent


def ssv_json(ssv) -> dict:
    return {"kind": ssv.kind, "points_m": ssv.points_m.tolist(), "radius_m": ssv.radius_m}


def model_json(env) -> tuple[list, list]:
    """E's obstacles and surfaces as the report's ``detected_obstacles`` and
    ``detected_surfaces``."""
    obstacles = [{"id": str(o.id), "ssvs": [ssv_json(s) for s in o.ssvs]}
                 for o in env.obstacles]
    surfaces = [{"id": str(s.id), "corners_m": np.asarray(s.corners_m).tolist(),
                 "normal": np.asarray(s.normal).tolist()} for s in env.surfaces]
    return obstacles, surfaces


def stats(values) -> dict:
    v = np.asarray(list(values), dtype=float)
    return {"avg": float(v.mean()), "max": float(v.max())} if len(v) else {}


def moving_track(scenario, tracks, t_s: float, period_s: float) -> list[dict]:
    """Per moving box: the track on it (its id and centre), its centre's error and the lag
    in frames (the past frame whose true centre the model is nearest)."""
    out = []
    for o in scenario.obstacles:
        if not o.moves:
            continue
        true = np.asarray(center_at(o.center_m, o.moves, t_s)[0], dtype=float)
        near = [t for t in tracks if t.surface is None
                and np.hypot(*(t.box.center_m[:2] - true[:2])) < 0.5 * max(o.size_m[:2]) + 0.1]
        if not near:
            out.append({"name": o.name, "track": None})
            continue
        t = min(near, key=lambda t: np.hypot(*(t.box.center_m[:2] - true[:2])))
        past = [np.hypot(*(t.box.center_m[:2]
                           - np.asarray(center_at(o.center_m, o.moves, t_s - j * period_s)[0])[:2]))
                for j in range(0, 15)]
        moving = np.hypot(*(np.asarray(center_at(o.center_m, o.moves, t_s - period_s)[0])
                            - true)[:2]) > 1e-4
        out.append({"name": o.name, "track": t.id,
                    "center_error_m": float(np.hypot(*(t.box.center_m[:2] - true[:2]))),
                    "lag_frames": int(np.argmin(past)) if moving else 0})
    return out


def show(meshcat, points_W, tracks) -> None:
    """The cloud and the detected boxes (grown by their SSV radius) in Meshcat."""
    from pydrake.geometry import Box, Rgba
    from pydrake.perception import BaseField, Fields, PointCloud

    cloud = PointCloud(len(points_W), Fields(BaseField.kXYZs))
    cloud.mutable_xyzs()[:] = points_W.T
    meshcat.SetObject("vision/cloud", cloud, point_size=0.01, rgba=Rgba(0.1, 0.4, 0.9, 1.0))
    meshcat.Delete("vision/tracks")
    for t in tracks:
        r = t.obstacle.ssvs[0].radius_m if t.obstacle is not None else 0.0
        path = f"vision/tracks/{t.id}"
        size = np.asarray(t.box.size_m) + 2.0 * r
        meshcat.SetObject(path, Box(*size), Rgba(0.2, 0.8, 0.3, 0.35) if t.surface is None
                          else Rgba(0.3, 0.5, 0.9, 0.35))
        meshcat.SetTransform(path, RigidTransform(RotationMatrix.MakeZRotation(t.box.yaw_rad),
                                                  t.box.center_m))


def plots(out_dir: Path, depth, points_W, tracks, objects, frames: list[dict]) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from lola.perception.tracking import box_corners

    out_dir.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(1, 3, figsize=(17, 5))
    im = ax[0].imshow(np.where(np.isfinite(depth), depth, np.nan), cmap="viridis")
    fig.colorbar(im, ax=ax[0], label="depth [m]")
    ax[0].set_title("last depth image")
    sub = points_W[:: max(1, len(points_W) // 20000)]
    ax[1].scatter(sub[:, 0], sub[:, 1], c=sub[:, 2], s=0.3, cmap="copper")
    for o in objects:
        if o.kind == "cylinder":
            a = np.linspace(0, 2 * np.pi, 40)
            xy = o.center_m[:2] + o.radius_m * np.column_stack([np.cos(a), np.sin(a)])
        else:
            xy = o.top_corners_m()[:, :2]
            xy = np.vstack([xy, xy[:1]])
        ax[1].plot(xy[:, 0], xy[:, 1], "k-", lw=1.0)
    for t in tracks:
        xy = box_corners(t.box)[:4, :2]
        xy = np.vstack([xy, xy[:1]])
        ax[1].plot(xy[:, 0], xy[:, 1], "-", color="tab:blue" if t.surface else "tab:green",
                   lw=1.5)
        ax[1].annotate(str(t.id), t.box.center_m[:2], fontsize=8)
    ax[1].set_aspect("equal")
    ax[1].set_xlabel("x [m]")
    ax[1].set_ylabel("y [m]")
    ax[1].set_title("cloud (height), true (black) and detected (green, surfaces blue)")
    names = sorted({o["name"] for f in frames for o in f["obstacles"]})
    for name in names:
        ts = [f["t_s"] for f in frames for o in f["obstacles"] if o["name"] == name]
        cs = [o["coverage"] for f in frames for o in f["obstacles"] if o["name"] == name]
        ax[2].plot(ts, cs, ".-", label=name)
    ax[2].axhline(0.99, color="k", ls="--", lw=0.8)
    ax[2].set_xlabel("t [s]")
    ax[2].set_ylabel("coverage")
    ax[2].set_ylim(0.0, 1.02)
    ax[2].legend(fontsize=8)
    ax[2].set_title("share of seen points inside the detected SSVs")
    fig.tight_layout()
    path = out_dir / "perception_check.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return [path]


def check_report(scenario_path, frames: list[dict], vision, context, cam, intr) -> dict:
    """The report (module docstring) of the evaluated ``frames``, E and the camera of the
    last frame in ``context``."""
    env = vision.GetOutputPort("environment").Eval(context)
    detected_obstacles, detected_surfaces = model_json(env)
    last = vision.frames(context)[-1]
    render_ms = [us / 1e3 for us in TIMING.samples("render")]
    coverages = [f["min_coverage"] for f in frames if f["min_coverage"] is not None]
    coverages_all = [min(o["coverage_all"] for o in f["obstacles"]) for f in frames
                     if f["obstacles"]]
    corner_errors = [max(s["corner_errors_m"]) for f in frames for s in f["surfaces"]
                     if s["detected"]]
    moving = [mv for f in frames for mv in f["moving"]]
    return {
        "scenario": str(scenario_path),
        "frames": len(frames),
        "timing_ms": {"pipeline": stats(f["pipeline_ms"] for f in frames),
                      "render": stats(render_ms)},
        "detected_obstacles": detected_obstacles,
        "detected_surfaces": detected_surfaces,
        "camera": {"X_WC": np.asarray(last.X_WC).tolist(), "width": cam.width,
                   "height": cam.height, "fov_y_deg": cam.fov_y_deg,
                   "fov_x_deg": math.degrees(intr.fov_x_rad), "range_m": list(cam.range_m)},
        "summary": {
            "min_coverage": min(coverages) if coverages else None,
            "frames_below_99_percent": sum(c < 0.99 for c in coverages),
            "max_incidence_deg": MAX_INCIDENCE_DEG,
            "min_coverage_all_points": min(coverages_all) if coverages_all else None,
            "missed": sorted({n for f in frames for n in f["missed"]}),
            "false_obstacles": sorted({i for f in frames for i in f["false_obstacles"]}),
            "volume_overhead": stats(f["volume_overhead"] for f in frames
                                     if f["volume_overhead"] is not None),
            "surface_corner_error_m": stats(corner_errors),
            "surfaces_detected_frames": sum(all(s["detected"] for s in f["surfaces"])
                                            for f in frames),
            "camera_pose_error_m": stats(f["camera_pose_error_m"] for f in frames),
            "moving": {
                "track_ids": sorted({mv["track"] for mv in moving if mv["track"] is not None}),
                "frames_untracked": sum(mv["track"] is None for mv in moving),
                "max_lag_frames": max((mv.get("lag_frames", 0) for mv in moving), default=0),
                "max_center_error_m": max((mv.get("center_error_m", 0.0) for mv in moving),
                                          default=0.0)},
        },
        "per_frame": frames,
    }


def print_report(report: dict) -> None:
    """The report in a few lines."""
    s = report["summary"]
    frames = report["per_frame"]
    t = report["timing_ms"]
    print(f"frames: {len(frames)}  pipeline {t['pipeline']['avg']:.1f} / "
          f"{t['pipeline']['max']:.1f} ms (avg / max)  render {t['render']['avg']:.1f} / "
          f"{t['render']['max']:.1f} ms")
    print(f"coverage: min {s['min_coverage']:.3f} (camera-facing, incidence <= "
          f"{MAX_INCIDENCE_DEG:.0f} deg; {s['min_coverage_all_points']:.3f} of all points), "
          f"frames below 99 %: {s['frames_below_99_percent']}  missed: {s['missed']}  "
          f"false: {s['false_obstacles']}")
    if s["volume_overhead"]:
        print(f"volume overhead: {s['volume_overhead']['avg']:.2f} avg, "
              f"{s['volume_overhead']['max']:.2f} max (detected / true - 1)")
    if s["surface_corner_error_m"]:
        print(f"platform corners: {1e3 * s['surface_corner_error_m']['avg']:.1f} / "
              f"{1e3 * s['surface_corner_error_m']['max']:.1f} mm (avg / max), surfaces in "
              f"{s['surfaces_detected_frames']} of {len(frames)} frames")
    print(f"camera pose estimate: {1e3 * s['camera_pose_error_m']['max']:.1f} mm max error")
    if s["moving"]["track_ids"] or s["moving"]["frames_untracked"]:
        mv = s["moving"]
        print(f"moving box: track ids {mv['track_ids']}, untracked in "
              f"{mv['frames_untracked']} frames, lag <= {mv['max_lag_frames']} frames, centre "
              f"error <= {1e3 * mv['max_center_error_m']:.0f} mm")


@clean_exits
def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    add_common_arguments(parser, REPO / "diagrams" / "perception_check.yaml")
    parser.add_argument("--walk", action="store_true",
                        help="walk 4 steps of the scenario's straight pattern while looking")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    scenario = load_scenario(args.scenario, text=args.scenario_text)
    scenario.perception.source = "vision"
    w = scenario.walk
    w.pattern, w.steps = "straight", 4
    w.start_delay_s = 0.5 if args.walk else 1.0e3  # standing: the steps after the run
    duration = args.duration or scenario.simulation_time_s or 2.0
    if args.walk and not args.duration:
        duration = max(duration, 0.5 + 5 * w.step_time_s + 1.0)
    if args.test:
        duration = min(duration, 0.5)
    meshcat = meshcat_for(args)
    walk = build_walk_diagram(scenario, meshcat=meshcat)
    vision, camera = walk.controller.vision, walk.station.camera
    cam = scenario.perception.camera
    intr = cam.intrinsics()
    period = 1.0 / cam.rate_hz
    head = walk.plant.GetBodyByName(HEAD_BODY)
    X_HC = RigidTransform(X_HC_camera(cam.mount_pitch_deg))
    TIMING.clear()
    sim = start_simulator(walk)
    rng = np.random.default_rng(0)
    frames, depth, points, tracks = [], None, np.zeros((0, 3)), ()
    for k in range(int(duration / period) + 1):
        t_capture = k * period
        sim.AdvanceTo(t_capture + 1e-6)
        root = sim.get_context()
        X_WC_true = (walk.plant.EvalBodyPoseInWorld(walk.plant.GetMyContextFromRoot(root), head)
                     @ X_HC).GetAsMatrix4()
        sim.AdvanceTo(t_capture + scenario.perception.processing_offset_s + 1e-4)
        root = sim.get_context()
        vctx = vision.GetMyContextFromRoot(root)
        log = vision.frames(vctx)
        if not log or abs(log[-1].t_s - t_capture) > 1e-6 or log[-1].skipped:
            continue
        depth = camera.GetOutputPort("depth_image_m").Eval(camera.GetMyContextFromRoot(root))
        env = vision.GetOutputPort("environment").Eval(vctx)
        tracks = vision.tracker(vctx).tracks
        points = depth_to_points_W(depth, intr, X_WC_true, tuple(cam.range_m))
        m = evaluate_frame(points, true_objects(scenario, t_capture), env, tracks, rng,
                           X_WC_true[:3, 3])
        m.update(t_s=t_capture, pipeline_ms=log[-1].pipeline_ms, tracks=len(tracks),
                 camera_pose_error_m=float(np.linalg.norm(log[-1].X_WC[:3, 3]
                                                          - X_WC_true[:3, 3])),
                 moving=moving_track(scenario, tracks, t_capture, period))
        frames.append(m)
        if meshcat is not None:
            show(meshcat, points[:: 4], tracks)
    if not frames:
        print("no frame was processed", file=sys.stderr)
        return 1
    last_context = vision.GetMyContextFromRoot(sim.get_context())
    report = check_report(args.scenario, frames, vision, last_context, cam, intr)
    print_report(report)
    if args.report:
        write_json(args.report, report)
    if args.plots:
        for p in plots(args.plots, depth, points, tracks, true_objects(scenario, duration),
                       frames):
            print(f"wrote {p}")
    if args.html and meshcat is not None:
        from lola.experiment import save_html
        save_html(meshcat, args.html)
    linger(args, walk)
    return 0


if __name__ == "__main__":
    sys.exit(main())
