"""`lps calibrate`: checkerboard calibration of one camera into the rig file lpsd reads.

Method: cv2.findChessboardCornersSBWithMeta (CALIB_CB_LARGER) first finds any chessboard and its
size, so a board of the wrong size is named and an image without one is rejected quickly; the
classic cv2.findChessboardCorners then finds the board of the given size and cv2.cornerSubPix
refines its corners (window scaled to the corner spacing). Images are rejected with a reason:
no board, a board of another size, blurred edges (cv2.estimateChessboardSharpness), low contrast,
or a per-image re-projection error beyond max(3 x median, 0.1 px) after a first calibration.
Pinhole: cv2.calibrateCameraExtended with the 5-coefficient model (k1 k2 p1 p2 k3), which gives
the parameters' standard deviations. Fisheye: cv2.fisheye.calibrate (k1..k4, no skew); its
standard deviations come from the same Gauss-Newton covariance, s^2 (J^T J)^-1 over intrinsics
and every view's pose, with s^2 = SSR / (2n - p) and J from cv2.fisheye.projectPoints.
Ocam (OCamCalib, Scaramuzza): lps.ocam_fit (linear estimate, then Levenberg-Marquardt over centre,
affine, polynomial and poses; sigma from the same s^2 (J^T J)^-1).
RMS re-projection error is OpenCV's: sqrt(mean over corners of |residual|^2) (2-D distance).

Pixel convention: OpenCV's pixel (0, 0) is the centre of the top-left pixel, the same as ours
(docs/conventions.md), so fx, fy, cx, cy and the distortion go into the rig file unchanged.
Output: the rig YAML of docs/camera_models.md (cameras: [{name, model, intrinsics}]), written
atomically only after everything succeeded, and an optional PNG report (coverage, per-image
error, parameters with sigma). docs/calibration.md.
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lps.atomic import atomic_write
from lps.errors import LpsError

IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm"}
MIN_VIEWS = {"pinhole": 6, "fisheye": 6, "ocam": 4}
MAX_EDGE_WIDTH_PX = 5.0  # estimateChessboardSharpness: 10-90 % rise width of the edges
MIN_CONTRAST_DN = 30.0
OUTLIER_FLOOR_PX = 0.1
PINHOLE_NAMES = ["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"]
FISHEYE_NAMES = ["fx", "fy", "cx", "cy", "k1", "k2", "k3", "k4"]


def _cv2():
    try:
        import cv2
    except ImportError as err:  # pragma: no cover - depends on the environment
        raise LpsError(
            "OpenCV for Python is not installed", "run `make deps` (opencv-contrib-python-headless)"
        ) from err
    return cv2


@dataclass
class Board:
    cols: int  # inner corners along a row (OpenCV patternSize.width)
    rows: int
    square_m: float

    @property
    def size(self) -> tuple[int, int]:
        return (self.cols, self.rows)

    def object_points(self) -> np.ndarray:
        j, i = np.mgrid[0 : self.rows, 0 : self.cols]
        pts = np.stack([i.ravel(), j.ravel(), np.zeros(i.size)], axis=1) * self.square_m
        return pts.astype(np.float64)


def parse_board(text: str) -> tuple[int, int]:
    try:
        cols, rows = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise LpsError(
            f"--board {text!r}: expected COLSxROWS inner corners", "e.g. --board 9x6"
        ) from None
    if cols < 2 or rows < 2:
        raise LpsError(f"--board {text!r}: at least 2x2 inner corners", "e.g. --board 9x6")
    return cols, rows


@dataclass
class Detection:
    path: Path
    corners: np.ndarray | None = None  # (n, 2) float64, OpenCV order
    reason: str = ""  # why the image was rejected; empty when used


def detect_corners(gray: np.ndarray, board: Board) -> tuple[np.ndarray | None, str]:
    """The board's inner corners (n x 2, OpenCV order) in an 8-bit image, or None and why not."""
    cv2 = _cv2()
    found, _, meta = cv2.findChessboardCornersSBWithMeta(gray, (3, 3), cv2.CALIB_CB_LARGER)
    if not found or meta is None:
        return None, "no board found"
    seen = tuple(sorted(meta.shape[:2]))
    sb_corners = None
    if seen != tuple(sorted(board.size)):
        # CALIB_CB_LARGER can take a paper edge for one more row; look for the exact size too.
        found, sb_corners = cv2.findChessboardCornersSB(gray, board.size)
        if not found:
            h, w = meta.shape[:2]
            return None, (
                f"a board of {max(w, h)}x{min(w, h)} inner corners, not {board.cols}x{board.rows} "
                f"(hint: --board {max(w, h)}x{min(w, h)} if that is the board)"
            )
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    found, corners = cv2.findChessboardCorners(gray, board.size, flags=flags)
    if not found and sb_corners is not None:
        found, corners = True, sb_corners
    if not found:
        return None, f"too few corners: the {board.cols}x{board.rows} board is not complete"
    corners = corners.reshape(-1, 2)
    spacing = np.linalg.norm(np.diff(corners.reshape(board.rows, board.cols, 2), axis=1), axis=2)
    half = int(np.clip(0.3 * spacing.min(), 3, 11))
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-4)
    refined = cv2.cornerSubPix(
        gray, corners.reshape(-1, 1, 2).copy(), (half, half), (-1, -1), criteria
    )
    refined = refined.reshape(-1, 2).astype(np.float64)
    sharp = cv2.estimateChessboardSharpness(
        gray, board.size, refined.astype(np.float32).reshape(-1, 1, 2)
    )
    edge_px, low, high = float(sharp[0][0]), float(sharp[0][1]), float(sharp[0][2])
    if high - low < MIN_CONTRAST_DN:
        return None, f"low contrast: {high - low:.0f} DN between dark and light squares"
    if not math.isfinite(edge_px) or edge_px > MAX_EDGE_WIDTH_PX:
        return None, f"blurry: edges {edge_px:.1f} px wide (limit {MAX_EDGE_WIDTH_PX:.0f} px)"
    return refined, ""


@dataclass
class Calibration:
    model: str
    width: int
    height: int
    K: np.ndarray
    dist: np.ndarray  # pinhole: k1 k2 p1 p2 k3; fisheye: k1..k4
    sigma: dict[str, float]  # standard deviation of each intrinsic parameter
    rms_px: float
    views: list[Path]
    per_view_rms_px: list[float]
    rvecs: list[np.ndarray]
    tvecs: list[np.ndarray]
    image_points: list[np.ndarray]
    rejected: list[tuple[Path, str]] = field(default_factory=list)
    n_params: int = 0

    @property
    def values(self) -> dict[str, float]:
        names = PINHOLE_NAMES if self.model == "pinhole" else FISHEYE_NAMES
        vals = [self.K[0, 0], self.K[1, 1], self.K[0, 2], self.K[1, 2], *self.dist.ravel()]
        return {n: float(v) for n, v in zip(names, vals, strict=True)}


def _fisheye_jacobian_sigma(obj, img, K, D, rvecs, tvecs):
    """Sigma of fx fy cx cy k1..k4 from the full Gauss-Newton normal matrix (intrinsics + poses)."""
    cv2 = _cv2()
    n_views = len(rvecs)
    n_in = 8
    rows, res = [], []
    for v in range(n_views):
        proj, jac = cv2.fisheye.projectPoints(obj.reshape(-1, 1, 3), rvecs[v], tvecs[v], K, D, 0.0)
        res.append((img[v] - proj.reshape(-1, 2)).ravel())
        # cv2.fisheye jacobian columns: f(2), c(2), k(4), rvec(3), tvec(3), alpha(1).
        block = np.zeros((jac.shape[0], n_in + 6 * n_views))
        block[:, :n_in] = jac[:, :8]
        block[:, n_in + 6 * v : n_in + 6 * v + 6] = jac[:, 8:14]
        rows.append(block)
    J = np.vstack(rows)
    r = np.concatenate(res)
    p = J.shape[1]
    s2 = float(r @ r) / (r.size - p)
    cov = s2 * np.linalg.inv(J.T @ J)
    return np.sqrt(np.diag(cov)[:n_in]), p


def _per_view_rms(model, obj, img, K, D, rvecs, tvecs) -> list[float]:
    cv2 = _cv2()
    out = []
    for v in range(len(rvecs)):
        if model == "pinhole":
            proj, _ = cv2.projectPoints(obj, rvecs[v], tvecs[v], K, D)
        else:
            proj, _ = cv2.fisheye.projectPoints(obj.reshape(-1, 1, 3), rvecs[v], tvecs[v], K, D)
        e = img[v] - proj.reshape(-1, 2)
        out.append(float(np.sqrt(np.mean(np.sum(e * e, axis=1)))))
    return out


def _solve(model, board, paths, points, size, ocam_degree=4):
    cv2 = _cv2()
    obj = board.object_points()
    w, h = size
    if model == "ocam":
        from lps import ocam_fit

        return ocam_fit.solve(obj, paths, points, size, ocam_degree)
    if model == "pinhole":
        objs = [obj.astype(np.float32)] * len(points)
        imgs = [p.astype(np.float32).reshape(-1, 1, 2) for p in points]
        crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 200, 1e-12)
        rms, K, D, rvecs, tvecs, std_in, _, _ = cv2.calibrateCameraExtended(
            objs, imgs, (w, h), None, None, flags=0, criteria=crit
        )
        D = D.ravel()[:5]
        std = std_in.ravel()[:9]
        n_params = 9 + 6 * len(points)
    else:
        objs = [obj.reshape(-1, 1, 3)] * len(points)
        imgs = [p.reshape(-1, 1, 2) for p in points]
        flags = cv2.fisheye.CALIB_RECOMPUTE_EXTRINSIC | cv2.fisheye.CALIB_FIX_SKEW
        crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 200, 1e-12)
        try:
            rms, K, D, rvecs, tvecs = cv2.fisheye.calibrate(
                objs, imgs, (w, h), np.eye(3), np.zeros(4), flags=flags, criteria=crit
            )
        except cv2.error as err:
            raise LpsError(
                f"the fisheye calibration did not converge: {err.msg.strip()}",
                "add views with the board nearer the image centre, or drop the worst images",
            ) from err
        D = D.ravel()
        std, n_params = _fisheye_jacobian_sigma(obj, points, K, D, rvecs, tvecs)
    names = PINHOLE_NAMES if model == "pinhole" else FISHEYE_NAMES
    per_view = _per_view_rms(model, obj, points, K, D, rvecs, tvecs)
    return Calibration(
        model=model,
        width=w,
        height=h,
        K=K,
        dist=D,
        sigma={n: float(s) for n, s in zip(names, std, strict=True)},
        rms_px=float(rms),
        views=list(paths),
        per_view_rms_px=per_view,
        rvecs=[np.asarray(r).ravel() for r in rvecs],
        tvecs=[np.asarray(t).ravel() for t in tvecs],
        image_points=list(points),
        n_params=n_params,
    )


def list_images(images_dir: Path) -> list[Path]:
    if not images_dir.is_dir():
        raise LpsError(f"{images_dir} is not a directory", "give the folder of checkerboard images")
    paths = sorted(p for p in images_dir.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    if not paths:
        raise LpsError(
            f"no images in {images_dir}",
            f"expected files ending {', '.join(sorted(IMAGE_SUFFIXES))}",
        )
    return paths


def read_gray_images(paths: list[Path]):
    """Yields (index, path, 8-bit gray image, reason) for each path: the image is None, with the
    reason, when the file does not read as an image or is not the size of the first one that did
    (every view of one calibration comes from one sensor mode)."""
    cv2 = _cv2()
    size = None
    for k, path in enumerate(paths):
        gray = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        if gray is None:
            yield k, path, None, "not a readable image"
        elif size is not None and (gray.shape[1], gray.shape[0]) != size:
            yield (
                k,
                path,
                None,
                f"{gray.shape[1]}x{gray.shape[0]} px, not {size[0]}x{size[1]} like the first image",
            )
        else:
            size = (gray.shape[1], gray.shape[0])
            yield k, path, gray, ""


def calibrate(
    paths: list[Path], board: Board, model: str, progress=None, ocam_degree: int = 4
) -> Calibration:
    """Detects, rejects and calibrates; raises LpsError when too few views remain.
    For model "ocam" the result is an lps.ocam_fit.OcamCalibration (same fields)."""
    if model not in MIN_VIEWS:
        raise LpsError(
            f"model {model!r} is not calibrated here", "use --model pinhole, fisheye or ocam"
        )
    detections: list[Detection] = []
    size = None
    for k, path, gray, reason in read_gray_images(paths):
        d = Detection(path, reason=reason)
        if gray is not None:
            size = size or (gray.shape[1], gray.shape[0])
            d.corners, d.reason = detect_corners(gray, board)
        detections.append(d)
        if progress:
            progress(f"[{k + 1}/{len(paths)}] {path.name}: {d.reason or 'board found'}")
    used = [d for d in detections if d.corners is not None]
    rejected = [(d.path, d.reason) for d in detections if d.corners is None]

    def too_few(n: int) -> LpsError:
        reasons = "; ".join(f"{p.name}: {r}" for p, r in rejected[:8])
        more = f" (and {len(rejected) - 8} more)" if len(rejected) > 8 else ""
        return LpsError(
            f"only {n} usable views of {len(paths)} images; a {model} calibration needs at least "
            f"{MIN_VIEWS[model]}" + (f" — rejected: {reasons}{more}" if rejected else ""),
            f"take {MIN_VIEWS[model] * 2}+ sharp images of the whole "
            f"{board.cols}x{board.rows} board, "
            "tilted up to ~40 degrees and covering the image corners; check --board and --square-m",
        )

    if len(used) < MIN_VIEWS[model]:
        raise too_few(len(used))
    while True:
        cal = _solve(
            model, board, [d.path for d in used], [d.corners for d in used], size, ocam_degree
        )
        errs = np.array(cal.per_view_rms_px)
        limit = max(3 * float(np.median(errs)), OUTLIER_FLOOR_PX)
        worst = int(np.argmax(errs))
        if errs[worst] <= limit:
            break
        rejected.append(
            (
                used[worst].path,
                f"re-projection error {errs[worst]:.3f} px > {limit:.3f} px (outlier)",
            )
        )
        if progress:
            progress(f"{used[worst].path.name}: outlier, {errs[worst]:.3f} px; calibrating again")
        del used[worst]
        if len(used) < MIN_VIEWS[model]:
            raise too_few(len(used))
    cal.rejected = rejected
    return cal


def _f(x: float) -> str:
    return repr(float(x))


FORWARD_RPY_DEG = (-90.0, 0.0, -90.0)  # docs/camera_models.md: a forward-looking camera


def rig_yaml(
    cal: Calibration,
    camera_name: str,
    source: str = "",
    rpy_body_camera_deg: tuple[float, float, float] = FORWARD_RPY_DEG,
) -> str:
    """The rig file of docs/camera_models.md for one camera.

    A checkerboard does not see the body frame: the orientation written is the mounting the
    user gives (default forward-looking) and the camera centre is the body origin."""
    v = cal.values
    if cal.model == "ocam":
        from lps import ocam_fit

        intrinsics = ocam_fit.intrinsics_yaml_lines(cal)
    else:
        intrinsics = [
            f"      width: {cal.width}",
            f"      height: {cal.height}",
            f"      fx: {_f(v['fx'])}",
            f"      fy: {_f(v['fy'])}",
            f"      cx: {_f(v['cx'])}",
            f"      cy: {_f(v['cy'])}",
        ]
        coeffs = ", ".join(_f(x) for x in cal.dist.ravel())
        intrinsics.append(
            f"      distortion: [{coeffs}]" if cal.model == "pinhole" else f"      k: [{coeffs}]"
        )
    lines = [
        "# Camera calibration written by `lps calibrate`"
        + (f" from {source}" if source else "")
        + " (docs/calibration.md).",
        f"# {len(cal.views)} views, RMS re-projection error {cal.rms_px:.4f} px; 1-sigma: "
        + ", ".join(f"{n} {s:.3g}" for n, s in cal.sigma.items()),
        "# Pixel convention: (0, 0) is the centre of the top-left pixel (OpenCV's and ours).",
        "cameras:",
        f"  - name: {camera_name}",
        f"    model: {cal.model}",
        "    intrinsics:",
        *intrinsics,
    ]
    rpy = ", ".join(_f(x) for x in rpy_body_camera_deg)
    lines += [
        "    # The mounting (not calibrated here): Z-Y-X roll, pitch, yaw of R_body_camera.",
        f"    rpy_body_camera_deg: [{rpy}]",
    ]
    return "\n".join(lines) + "\n"


def write_report(cal: Calibration, path: Path, board: Board) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(13, 5.2), gridspec_kw={"width_ratios": [1.4, 1]})
    ax = axes[0]
    for k, pts in enumerate(cal.image_points):
        ax.plot(pts[:, 0], pts[:, 1], ".", ms=3, color=plt.cm.tab20(k % 20))
    ax.set_xlim(-0.5, cal.width - 0.5)
    ax.set_ylim(cal.height - 0.5, -0.5)
    ax.set_aspect("equal")
    ax.set_title(f"coverage: corners of {len(cal.views)} views")
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    ax = axes[1]
    ax.bar(range(len(cal.views)), cal.per_view_rms_px, color="tab:blue")
    ax.axhline(cal.rms_px, color="k", ls="--", lw=1, label=f"overall {cal.rms_px:.4f} px")
    ax.set_xticks(range(len(cal.views)), [p.stem for p in cal.views], rotation=90, fontsize=6)
    ax.set_ylabel("RMS re-projection error (px)")
    ax.legend()
    text = "\n".join(f"{n} = {cal.values[n]:.6g} ± {cal.sigma[n]:.2g}" for n in cal.values)
    if cal.rejected:
        text += f"\nrejected {len(cal.rejected)}: " + "; ".join(
            f"{p.name}: {r}" for p, r in cal.rejected[:4]
        )
    fig.suptitle(
        f"{cal.model} calibration, {board.cols}x{board.rows} board, {board.square_m} m squares"
    )
    fig.text(0.01, 0.01, text, fontsize=7, family="monospace", va="bottom")
    fig.subplots_adjust(bottom=0.36)
    with atomic_write(path, binary=True) as f:
        fig.savefig(f, format="png", dpi=110)
    plt.close(fig)


def summary(cal: Calibration) -> str:
    lines = [f"{cal.model}: {len(cal.views)} views, RMS re-projection error {cal.rms_px:.4f} px"]
    lines += [f"  {n:>2} = {cal.values[n]: .8g}  ± {cal.sigma[n]:.3g}" for n in cal.values]
    for p, e in zip(cal.views, cal.per_view_rms_px, strict=True):
        lines.append(f"  {p.name}: {e:.4f} px")
    for p, r in cal.rejected:
        lines.append(f"  rejected {p.name}: {r}")
    return "\n".join(lines)


FIELD_BINARY = "lps-field-calibrate"


def field_calibrate(
    log: str,
    out: str,
    config: str | None = None,
    free: str | None = None,
    report: str | None = None,
    binary: Path | None = None,
) -> str:
    """In-field refinement (docs/calibration.md): runs lps-field-calibrate on an lpsd
    observation log, which writes the refined rig atomically; returns its summary."""
    if not Path(log).is_file():
        raise LpsError(f"{log}: no such file", "record one with `lpsd --observations FILE`")
    if binary is None:
        root = Path(__file__).resolve().parents[2]
        dirs = [Path(os.environ["LPS_BUILD_DIR"])] if os.environ.get("LPS_BUILD_DIR") else []
        found = [d / "bin" / FIELD_BINARY for d in [*dirs, root / "build"]]
        found = [p for p in found if p.is_file()] or [shutil.which(FIELD_BINARY)]
        if not found[0]:
            raise LpsError(
                f"{FIELD_BINARY} not found", "build it (`make build`) or set LPS_BUILD_DIR"
            )
        binary = Path(found[0])
    cmd = [str(binary), "--observations", log, "--out", out]
    for flag, value in (("--config", config), ("--free", free), ("--report", report)):
        if value:
            cmd += [flag, value]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        message = proc.stderr.strip().splitlines()[0] if proc.stderr.strip() else ""
        raise LpsError(message or f"exit {proc.returncode}", f"`{' '.join(cmd)}` failed")
    return proc.stdout.rstrip("\n")


def run(args: argparse.Namespace) -> int:
    if args.field:
        print(field_calibrate(args.field, args.out, args.config, args.free, args.field_report))
        return 0
    if not args.images_dir:
        raise LpsError("give IMAGES_DIR or --field LOG", "lps calibrate --help")
    if args.rig or args.board_type == "charuco":  # ChArUco and rigs: lps.charuco, lps.rig_calibrate
        from lps import rig_calibrate

        return rig_calibrate.run(args)
    cols, rows = parse_board(args.board)
    if not args.square_m > 0:
        raise LpsError(f"--square-m {args.square_m}: must be positive", "the square side in metres")
    board = Board(cols, rows, args.square_m)
    paths = list_images(Path(args.images_dir))

    def progress(msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)

    if args.ocam_results and args.model != "ocam":
        raise LpsError("--ocam-results needs --model ocam", "drop --ocam-results")
    cal = calibrate(paths, board, args.model, progress=progress, ocam_degree=args.ocam_degree)
    # Everything is computed before anything is written: a failed run leaves the old file.
    text = rig_yaml(cal, args.camera_name, str(args.images_dir), tuple(args.rpy_body_camera_deg))
    with atomic_write(args.out) as f:
        f.write(text)
    if args.ocam_results:
        from lps import ocam_fit

        with atomic_write(args.ocam_results) as f:
            f.write(ocam_fit.calib_results_txt(cal))
    if args.report:
        write_report(cal, Path(args.report), board)
    print(summary(cal))
    extra = [x for x in (args.report, args.ocam_results) if x]
    print(f"wrote {args.out}" + "".join(f" and {x}" for x in extra))
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "calibrate",
        help="calibrate a camera from checkerboard images into a rig file",
        description="Checkerboard calibration (pinhole, fisheye or ocam) into the rig YAML "
        "lpsd reads.",
    )
    p.add_argument(
        "images_dir", metavar="IMAGES_DIR", nargs="?", help="folder of checkerboard images"
    )
    p.add_argument(
        "--field", metavar="LOG", help="in-field refinement from an lpsd observation log"
    )
    p.add_argument("--config", help="--field: the lpsd config (default: the log's)")
    p.add_argument("--free", help="--field: free parameters, e.g. fx,fy,cx,cy,k1,k2,rotation")
    p.add_argument("--field-report", help="--field: JSON report to write")
    p.add_argument("--board", default="9x6", help="inner corners COLSxROWS (default 9x6)")
    p.add_argument("--square-m", type=float, default=0.04, help="square side, metres")
    p.add_argument("--model", choices=["pinhole", "fisheye", "ocam"], default="pinhole")
    p.add_argument(
        "--ocam-degree", type=int, default=4, help="ocam: degree of pol (default 4, the thesis')"
    )
    p.add_argument(
        "--ocam-results", help="ocam: also write OCamCalib's calib_results.txt (lpsd reads it)"
    )
    p.add_argument("--out", required=True, help="rig YAML to write (atomically)")
    p.add_argument("--report", help="PNG report: coverage, per-image error, parameters")
    p.add_argument("--camera-name", default="front", help="camera name in the rig file")
    p.add_argument(
        "--rpy-body-camera-deg",
        type=float,
        nargs=3,
        default=list(FORWARD_RPY_DEG),
        metavar=("ROLL", "PITCH", "YAW"),
        help="the camera's mounting written into the rig file (default -90 0 -90: forward)",
    )
    from lps import rig_calibrate

    rig_calibrate.add_arguments(p)
    p.set_defaults(func=run)
