"""`lps calibrate --rig`: the extrinsics between the cameras of a rig from shared board views, and
to the body frame from a documented procedure; also the CLI of the ChArUco path.

Layout: IMAGES_DIR/<camera>/<view>.png, one folder per camera named as in the rig file; images
of the same <view> name were taken at the same moment (the board did not move between them).

Method:
1. Each camera's intrinsics are calibrated from all of its own images (checkerboard or ChArUco,
   lps.calibrate / lps.charuco: the same rejections) or loaded with --intrinsics-from RIG.yaml.
   Every usable view gets that camera's board pose (the calibration's, or PnP on the undistorted
   corners when the intrinsics are loaded).
2. Views seen by two or more cameras are the shared views; a view seen by one camera only
   served its intrinsics and is not used here. Each camera needs --min-shared-views views in
   common with the reference camera, else an error says how many it had.
3. A joint Levenberg-Marquardt with the intrinsics fixed: unknowns the pose of every other
   camera in the reference camera's frame (R_ref_camera = R^ exp([d]x), right perturbation as in
   docs/conventions.md, and t_ref_camera_m) and the board's pose in the reference frame for every
   shared view; residuals every detected corner of every camera in those views, projected through
   that camera's model (cv2.projectPoints / cv2.fisheye.projectPoints, so any model OpenCV
   projects; the Jacobian by central differences, block by block). σ = sqrt(diag(s² (JᵀJ)⁻¹)),
   s² = SSR / (2n - p): conditional on the intrinsics (their own error is not propagated).
4. The body frame, one of two procedures (docs/calibration.md):
   a. mounting + lever arm (default): the reference camera's R_body_camera from
      --rpy-body-camera-deg (Z-Y-X roll, pitch, yaw; default forward-looking) and its centre
      from --t-body-camera-m (tape-measured from the body origin); the other cameras follow
      through the calibrated relative poses.
   b. surveyed board: --body-board VIEW with --board-rpy-body-deg and --board-t-body-m, the pose
      of the board's frame (origin at its first inner corner, x along a row, z into the board)
      in the body frame for one view in which the reference camera sees the board; that view's
      board pose gives T_body_ref = T_body_board · T_board_ref.
5. The rig YAML (every camera: intrinsics, R_body_camera rows, t_body_camera_m) is written
   atomically after everything succeeded; a failed run leaves the old file.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lps import calibrate as cal_mod
from lps import charuco
from lps.atomic import atomic_write
from lps.errors import LpsError

MIN_SHARED_VIEWS = 4


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The ChArUco and rig options of `lps calibrate`."""
    p.add_argument(
        "--board-type",
        choices=["chessboard", "charuco"],
        default="chessboard",
        help="chessboard (--board counts inner corners) or charuco (--board counts squares)",
    )
    p.add_argument(
        "--marker-m", type=float, help="charuco: marker side, metres (default 0.7 x square)"
    )
    p.add_argument(
        "--dictionary",
        default="DICT_4X4_50",
        help="charuco: ArUco dictionary (default DICT_4X4_50)",
    )
    p.add_argument(
        "--rig",
        action="store_true",
        help="IMAGES_DIR holds one folder per camera of simultaneous views: calibrate the rig",
    )
    p.add_argument(
        "--reference-camera", help="--rig: the camera the body frame hangs on (default: first)"
    )
    p.add_argument(
        "--t-body-camera-m",
        type=float,
        nargs=3,
        default=[0.0, 0.0, 0.0],
        metavar=("X", "Y", "Z"),
        help="--rig: the reference camera's centre in the body frame (tape-measured lever arm)",
    )
    p.add_argument(
        "--body-board", metavar="VIEW", help="--rig: a view with the board at a surveyed pose"
    )
    p.add_argument(
        "--board-rpy-body-deg",
        type=float,
        nargs=3,
        metavar=("ROLL", "PITCH", "YAW"),
        help="--body-board: the board frame's orientation in the body frame",
    )
    p.add_argument(
        "--board-t-body-m",
        type=float,
        nargs=3,
        metavar=("X", "Y", "Z"),
        help="--body-board: the board's first inner corner in the body frame",
    )
    p.add_argument(
        "--min-shared-views",
        type=int,
        default=MIN_SHARED_VIEWS,
        help=f"--rig: views each camera must share with the reference (default {MIN_SHARED_VIEWS})",
    )
    p.add_argument(
        "--camera-model",
        action="append",
        default=[],
        metavar="CAMERA=MODEL",
        help="--rig: this camera's model when not --model's (repeat per camera)",
    )
    p.add_argument(
        "--intrinsics-from",
        metavar="RIG.yaml",
        help="--rig: take the intrinsics from this rig file",
    )


def rotation_from_rpy_deg(rpy_deg) -> np.ndarray:
    """docs/conventions.md: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = (math.radians(a) for a in rpy_deg)
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return Rz @ Ry @ Rx


def _rodrigues(v) -> np.ndarray:
    cv2 = cal_mod._cv2()
    return cv2.Rodrigues(np.asarray(v, dtype=np.float64).reshape(3, 1))[0]


def _rvec(R) -> np.ndarray:
    cv2 = cal_mod._cv2()
    return cv2.Rodrigues(np.asarray(R, dtype=np.float64))[0].ravel()


@dataclass
class CameraIntrinsics:
    name: str
    model: str
    width: int
    height: int
    K: np.ndarray
    dist: np.ndarray
    cal: cal_mod.Calibration | None = None  # None when loaded from a file
    sigma: dict[str, float] = field(default_factory=dict)  # of the joint fit
    # view stem -> (object points, image points, R_camera_board, t_camera_board_m)
    views: dict[str, tuple] = field(default_factory=dict)


@dataclass
class RigResult:
    reference: str
    cameras: list[CameraIntrinsics]
    R_ref_camera: dict[str, np.ndarray]
    t_ref_camera_m: dict[str, np.ndarray]
    sigma_rot_deg: dict[str, np.ndarray]  # about the camera's own axes (right perturbation)
    sigma_t_m: dict[str, np.ndarray]  # in the reference camera's frame
    shared_views: list[str]
    shared_with_reference: dict[str, int]
    rms_px: float
    rms_px_by_camera: dict[str, float]
    R_ref_board: dict[str, np.ndarray]
    t_ref_board_m: dict[str, np.ndarray]
    R_body_camera: dict[str, np.ndarray] = field(default_factory=dict)
    t_body_camera_m: dict[str, np.ndarray] = field(default_factory=dict)
    body_procedure: str = ""
    rms_shared_px: float = 0.0
    free_intrinsics: bool = True


def _pnp(cam: CameraIntrinsics, obj, img):
    """Board pose from the undistorted corners (any model OpenCV undistorts)."""
    cv2 = cal_mod._cv2()
    pts = img.reshape(-1, 1, 2).astype(np.float64)
    if cam.model == "pinhole":
        und = cv2.undistortPoints(pts, cam.K, cam.dist)
    else:
        und = cv2.fisheye.undistortPoints(pts, cam.K, cam.dist)
    ok, rvec, tvec = cv2.solvePnP(obj, und, np.eye(3), None, flags=cv2.SOLVEPNP_ITERATIVE)
    if not ok:
        return None
    return _rodrigues(rvec), tvec.ravel()


def load_intrinsics(path: Path, name: str) -> CameraIntrinsics:
    import yaml

    try:
        doc = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as err:
        raise LpsError(f"{path}: cannot read the rig file: {err}", "give a rig YAML") from err
    for cam in (doc or {}).get("cameras", []):
        if cam.get("name") != name:
            continue
        model, i = cam.get("model"), cam.get("intrinsics", {})
        if model not in ("pinhole", "fisheye"):
            raise LpsError(
                f"{path}: camera {name!r} is {model!r}", "--rig fits pinhole and fisheye cameras"
            )
        K = np.array([[i["fx"], 0, i["cx"]], [0, i["fy"], i["cy"]], [0, 0, 1]], dtype=np.float64)
        d = np.array(i.get("distortion" if model == "pinhole" else "k", []), dtype=np.float64)
        if model == "pinhole":  # k1 k2 p1 p2 k3 [k4 k5 k6]: OpenCV takes 5 or 8
            d = np.concatenate([d, np.zeros((5 if d.size <= 5 else 8) - d.size)])
            if d.size == 8 and not np.any(d[5:]):
                d = d[:5]
        else:
            d = np.concatenate([d, np.zeros(4 - d.size)])
        return CameraIntrinsics(name, model, int(i["width"]), int(i["height"]), K, d)
    raise LpsError(f"{path}: no camera named {name!r}", "the folder names must be the camera names")


def _camera_folders(images_dir: Path) -> list[Path]:
    if not images_dir.is_dir():
        raise LpsError(f"{images_dir} is not a directory", "give the folder of camera folders")
    dirs = sorted(
        d
        for d in images_dir.iterdir()
        if d.is_dir() and any(p.suffix.lower() in cal_mod.IMAGE_SUFFIXES for p in d.iterdir())
    )
    if len(dirs) < 2:
        raise LpsError(
            f"{images_dir}: {len(dirs)} camera folder(s) with images; a rig needs two or more",
            "lay the images out as IMAGES_DIR/<camera>/view_NNN.png, the same NNN for the "
            "images taken together",
        )
    return dirs


def _board(args):
    cols, rows = cal_mod.parse_board(args.board)
    if not args.square_m > 0:
        raise LpsError(f"--square-m {args.square_m}: must be positive", "the square side in metres")
    if args.board_type == "charuco":
        marker = args.marker_m if args.marker_m is not None else 0.7 * args.square_m
        board = charuco.CharucoBoard(cols, rows, args.square_m, marker, args.dictionary)
        board.check()
        return board
    return cal_mod.Board(cols, rows, args.square_m)


def calibrate_camera(folder: Path, board, model: str, progress=None):
    paths = cal_mod.list_images(folder)
    if isinstance(board, charuco.CharucoBoard):
        return charuco.calibrate(paths, board, model, progress)
    return cal_mod.calibrate(paths, board, model, progress)


def _camera_from_calibration(name: str, cal, board) -> CameraIntrinsics:
    cam = CameraIntrinsics(name, cal.model, cal.width, cal.height, cal.K, cal.dist.ravel(), cal)
    for k, path in enumerate(cal.views):
        obj = cal.object_points[k] if hasattr(cal, "object_points") else board.object_points()
        cam.views[path.stem] = (obj, cal.image_points[k], _rodrigues(cal.rvecs[k]), cal.tvecs[k])
    return cam


def _camera_from_file(name: str, folder: Path, board, rig_file: Path, progress=None):
    cv2 = cal_mod._cv2()
    cam = load_intrinsics(rig_file, name)
    detector = charuco.Detector(board) if isinstance(board, charuco.CharucoBoard) else None
    for path in cal_mod.list_images(folder):
        gray = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        if gray is None or (gray.shape[1], gray.shape[0]) != (cam.width, cam.height):
            reason = "not a readable image" if gray is None else "not the rig file's image size"
        elif detector is not None:
            ids, pts, reason = detector.detect(gray)
            obj = board.object_points(ids) if ids is not None else None
        else:
            pts, reason = cal_mod.detect_corners(gray, board)
            obj = board.object_points()
        if not reason:
            pose = _pnp(cam, obj, pts)
            if pose is None:
                reason = "no board pose (PnP failed)"
            else:
                cam.views[path.stem] = (obj, pts, pose[0], pose[1])
        if progress:
            progress(f"{name}/{path.name}: {reason or 'board found'}")
    return cam


def _intrinsic_vector(cam: CameraIntrinsics) -> np.ndarray:
    K = cam.K
    return np.concatenate([[K[0, 0], K[1, 1], K[0, 2], K[1, 2]], cam.dist.ravel()])


def _intrinsic_names(cam: CameraIntrinsics) -> list[str]:
    if cam.model == "fisheye":
        return cal_mod.FISHEYE_NAMES
    extra = ["k4", "k5", "k6"] if cam.dist.size == 8 else []
    return cal_mod.PINHOLE_NAMES + extra


def _K_D(x: np.ndarray):
    K = np.array([[x[0], 0, x[2]], [0, x[1], x[3]], [0, 0, 1]], dtype=np.float64)
    return K, np.array(x[4:], dtype=np.float64)


class _Problem:
    """The joint fit of step 3: parameter blocks, residuals and a block-wise Jacobian.

    Parameter blocks: each camera's intrinsics (when free), each other camera's pose in the
    reference frame (R^ exp([d]x), t), and each view's board pose: in the reference frame for
    a view two or more cameras see, in the camera's own frame for a view only one sees."""

    def __init__(self, cameras, ref, free_intrinsics, R_ref_cam, t_ref_cam, boards):
        self.cams = cameras
        self.ref = ref
        self.intr = {c.name: _intrinsic_vector(c) for c in cameras}
        self.R_cam, self.t_cam = dict(R_ref_cam), dict(t_ref_cam)
        self.boards = dict(boards)  # stem -> [frame (camera name or None = reference), R, t]
        self.blocks = [(c, s) for c in cameras for s in sorted(c.views)]
        col = 0
        self.col_intr = {}
        if free_intrinsics:
            for c in cameras:
                self.col_intr[c.name] = col
                col += self.intr[c.name].size
        self.col_cam = {}
        for c in cameras:
            if c.name != ref:
                self.col_cam[c.name] = col
                col += 6
        self.col_board = {}
        for stem in sorted(self.boards):
            self.col_board[stem] = col
            col += 6
        self.n = col
        self.h_intr = {n: np.maximum(1e-6, 1e-6 * np.abs(v)) for n, v in self.intr.items()}

    def _block(self, cam, stem, part=None, k=0, h=0.0):
        """Residuals of one camera's view; `part` ('intr', 'cam', 'board') perturbs entry k."""
        obj, img, _, _ = cam.views[stem]
        x = self.intr[cam.name]
        if part == "intr":
            x = x.copy()
            x[k] += h
        frame, Rb, tb = self.boards[stem]
        if part == "board":
            d = np.zeros(6)
            d[k] = h
            Rb, tb = Rb @ _rodrigues(d[:3]), tb + d[3:]
        if frame is not None or cam.name == self.ref:
            R, t = Rb, tb
        else:
            Rc, tc = self.R_cam[cam.name], self.t_cam[cam.name]
            if part == "cam":
                d = np.zeros(6)
                d[k] = h
                Rc, tc = Rc @ _rodrigues(d[:3]), tc + d[3:]
            R, t = Rc.T @ Rb, Rc.T @ (tb - tc)
        K, D = _K_D(x)
        return (charuco.project(cam.model, obj, _rvec(R), t, K, D) - img).ravel()

    def residuals(self):
        return np.concatenate([self._block(c, s) for c, s in self.blocks])

    def jacobian(self):
        rows = [2 * len(c.views[s][1]) for c, s in self.blocks]
        J = np.zeros((sum(rows), self.n))
        r0 = 0
        for (c, s), m in zip(self.blocks, rows, strict=True):
            parts = [("board", self.col_board[s], [1e-6] * 6)]
            if c.name in self.col_intr:
                parts.append(("intr", self.col_intr[c.name], self.h_intr[c.name]))
            if c.name in self.col_cam and self.boards[s][0] is None:
                parts.append(("cam", self.col_cam[c.name], [1e-6] * 6))
            for part, col, steps in parts:
                for k, h in enumerate(steps):
                    J[r0 : r0 + m, col + k] = (
                        self._block(c, s, part, k, h) - self._block(c, s, part, k, -h)
                    ) / (2 * h)
            r0 += m
        return J

    def apply(self, dx):
        for n, c0 in self.col_intr.items():
            self.intr[n] = self.intr[n] + dx[c0 : c0 + self.intr[n].size]
        for n, c0 in self.col_cam.items():
            self.R_cam[n] = self.R_cam[n] @ _rodrigues(dx[c0 : c0 + 3])
            self.t_cam[n] = self.t_cam[n] + dx[c0 + 3 : c0 + 6]
        for s, c0 in self.col_board.items():
            frame, R, t = self.boards[s]
            self.boards[s] = [frame, R @ _rodrigues(dx[c0 : c0 + 3]), t + dx[c0 + 3 : c0 + 6]]

    def state(self):
        return (dict(self.intr), dict(self.R_cam), dict(self.t_cam), dict(self.boards))

    def restore(self, st):
        self.intr, self.R_cam, self.t_cam, self.boards = (dict(x) for x in st)

    def solve(self, progress=None, max_iter=100):
        r = self.residuals()
        cost = float(r @ r)
        lam = 1e-3
        for it in range(max_iter):
            J = self.jacobian()
            A, g = J.T @ J, J.T @ r
            improved = False
            for _ in range(20):
                dx = np.linalg.solve(A + lam * np.diag(np.diag(A)), -g)
                saved = self.state()
                self.apply(dx)
                r_new = self.residuals()
                c_new = float(r_new @ r_new)
                if c_new < cost:
                    improved = True
                    lam = max(lam / 10, 1e-12)
                    break
                self.restore(saved)
                lam *= 10
            if not improved:
                break
            rel = (cost - c_new) / max(cost, 1e-300)
            r, cost = r_new, c_new
            if progress:
                progress(
                    f"rig fit: iteration {it + 1}, RMS {math.sqrt(cost / (r.size / 2)):.4f} px"
                )
            if rel < 1e-10:
                break
        J = self.jacobian()
        cov = cost / (r.size - self.n) * np.linalg.inv(J.T @ J)
        return r, cov


def _mean_rotation(Rs) -> np.ndarray:
    U, _, Vt = np.linalg.svd(sum(Rs))
    R = U @ Vt
    if np.linalg.det(R) < 0:
        R = U @ np.diag([1, 1, -1]) @ Vt
    return R


def calibrate_rig(
    cameras: list[CameraIntrinsics],
    reference: str,
    min_shared: int,
    progress=None,
    free_intrinsics: bool = True,
):
    """Relative poses of the cameras to the reference one from their shared views (steps 2-3);
    with free_intrinsics every camera's intrinsics are refined in the same fit, so the σ of
    the relative poses include the intrinsics' uncertainty."""
    by_name = {c.name: c for c in cameras}
    if reference not in by_name:
        raise LpsError(
            f"--reference-camera {reference!r} is not one of {sorted(by_name)}",
            "name a camera folder",
        )
    ref = by_name[reference]
    shared_with_ref = {}
    for c in cameras:
        if c.name == reference:
            continue
        common = sorted(set(c.views) & set(ref.views))
        shared_with_ref[c.name] = len(common)
        if len(common) < min_shared:
            raise LpsError(
                f"only {len(common)} views in which both {reference} and {c.name} see the board; "
                f"the rig calibration needs at least {min_shared}",
                "take images at the same moment with both cameras (the same view_NNN name in "
                "each camera's folder), the board seen by both, at several distances and tilts"
                + ("" if c.views else f"; no usable view of {c.name} at all"),
            )
    seen = {}
    for c in cameras:
        for s in c.views:
            seen.setdefault(s, []).append(c.name)
    stems = sorted(s for s, names in seen.items() if len(names) >= 2)
    # Initial values: each camera's pose through the views it shares with the reference.
    R0, t0 = {}, {}
    for c in cameras:
        if c.name == reference:
            continue
        Rs, ts = [], []
        for s in sorted(set(c.views) & set(ref.views)):
            _, _, Rr, tr = ref.views[s]
            _, _, Rc, tc = c.views[s]
            R = Rr @ Rc.T  # R_ref_cam
            Rs.append(R)
            ts.append(tr - R @ tc)
        R0[c.name] = _mean_rotation(Rs)
        t0[c.name] = np.median(np.array(ts), axis=0)
    boards = {}
    for s, names in seen.items():
        if len(names) == 1:
            _, _, R, t = by_name[names[0]].views[s]
            boards[s] = [names[0], R, t]
        elif s in ref.views:
            boards[s] = [None, ref.views[s][2], ref.views[s][3]]
        else:
            _, _, Rc, tc = by_name[names[0]].views[s]
            boards[s] = [None, R0[names[0]] @ Rc, R0[names[0]] @ tc + t0[names[0]]]
    problem = _Problem(cameras, reference, free_intrinsics, R0, t0, boards)
    r, cov = problem.solve(progress)
    res = r.reshape(-1, 2)
    by_cam, shared_res, k = {}, [], 0
    for c, s in problem.blocks:
        m = len(c.views[s][1])
        by_cam.setdefault(c.name, []).append(res[k : k + m])
        if s in stems:
            shared_res.append(res[k : k + m])
        k += m
    rms_by = {
        n: float(np.sqrt(np.mean(np.sum(np.concatenate(v) ** 2, axis=1))))
        for n, v in by_cam.items()
    }
    sig_rot, sig_t = {}, {}
    for n, c0 in problem.col_cam.items():
        sd = np.sqrt(np.diag(cov)[c0 : c0 + 6])
        sig_rot[n], sig_t[n] = np.degrees(sd[:3]), sd[3:]
    for c in cameras:
        c.K, c.dist = _K_D(problem.intr[c.name])
        if c.name in problem.col_intr:
            c0 = problem.col_intr[c.name]
            sd = np.sqrt(np.diag(cov)[c0 : c0 + problem.intr[c.name].size])
            c.sigma = dict(zip(_intrinsic_names(c), map(float, sd), strict=True))
    R_cam = {reference: np.eye(3), **problem.R_cam}
    t_cam = {reference: np.zeros(3), **problem.t_cam}
    shared = np.concatenate(shared_res)
    return RigResult(
        reference=reference,
        cameras=cameras,
        R_ref_camera=R_cam,
        t_ref_camera_m=t_cam,
        sigma_rot_deg=sig_rot,
        sigma_t_m=sig_t,
        shared_views=stems,
        shared_with_reference=shared_with_ref,
        rms_px=float(np.sqrt(np.mean(np.sum(res * res, axis=1)))),
        rms_px_by_camera=rms_by,
        R_ref_board={s: b[1] for s, b in problem.boards.items() if b[0] is None},
        t_ref_board_m={s: b[2] for s, b in problem.boards.items() if b[0] is None},
        rms_shared_px=float(np.sqrt(np.mean(np.sum(shared * shared, axis=1)))),
        free_intrinsics=free_intrinsics,
    )


def calibrate_rig_folder(
    images_dir: Path,
    board,
    model: str = "pinhole",
    models: dict[str, str] | None = None,
    reference: str | None = None,
    min_shared: int = MIN_SHARED_VIEWS,
    intrinsics_from: Path | None = None,
    progress=None,
) -> RigResult:
    """Steps 1-3 on IMAGES_DIR/<camera>/<view>.png: every camera's intrinsics (`models` names
    a camera's model when not `model`; `intrinsics_from` loads them and keeps them fixed), then
    the joint fit. The body frame is to_body()'s."""
    folders = _camera_folders(Path(images_dir))
    models = dict(models or {})
    unknown = sorted(set(models) - {f.name for f in folders})
    if unknown:
        raise LpsError(
            f"--camera-model names {unknown}, not camera folders of {images_dir}",
            "the camera folders are " + ", ".join(f.name for f in folders),
        )
    cameras = []
    for folder in folders:
        if progress:
            progress(f"camera {folder.name}:")
        if intrinsics_from is not None:
            cameras.append(_camera_from_file(folder.name, folder, board, intrinsics_from, progress))
        else:
            cal = calibrate_camera(folder, board, models.get(folder.name, model), progress)
            cameras.append(_camera_from_calibration(folder.name, cal, board))
    return calibrate_rig(
        cameras, reference or cameras[0].name, min_shared, progress, intrinsics_from is None
    )


def to_body(
    rig: RigResult,
    rpy_body_ref_deg=cal_mod.FORWARD_RPY_DEG,
    t_body_ref_m=(0.0, 0.0, 0.0),
    body_board: str | None = None,
    board_rpy_body_deg=None,
    board_t_body_m=None,
) -> RigResult:
    """Step 4: every camera's T_body_camera (procedure a, or b with body_board)."""
    ref = next(c for c in rig.cameras if c.name == rig.reference)
    if body_board is not None:
        if board_rpy_body_deg is None or board_t_body_m is None:
            raise LpsError(
                "--body-board needs --board-rpy-body-deg and --board-t-body-m",
                "the surveyed pose of the board in the body frame (docs/calibration.md)",
            )
        if body_board in rig.R_ref_board:
            R_rb, t_rb = rig.R_ref_board[body_board], rig.t_ref_board_m[body_board]
        elif body_board in ref.views:
            R_rb, t_rb = ref.views[body_board][2], ref.views[body_board][3]
        else:
            raise LpsError(
                f"--body-board {body_board}: the reference camera {rig.reference} has no usable "
                "view of that name",
                f"name a view ({', '.join(sorted(ref.views)[:5])}, ...) in which "
                f"{rig.reference} sees the surveyed board",
            )
        R_bb = rotation_from_rpy_deg(board_rpy_body_deg)
        t_bb = np.asarray(board_t_body_m, dtype=np.float64)
        R_body_ref = R_bb @ R_rb.T
        t_body_ref = t_bb - R_body_ref @ t_rb
        rig.body_procedure = (
            f"surveyed board in view {body_board} at rpy {list(board_rpy_body_deg)} deg, "
            f"t {list(board_t_body_m)} m"
        )
    else:
        R_body_ref = rotation_from_rpy_deg(rpy_body_ref_deg)
        t_body_ref = np.asarray(t_body_ref_m, dtype=np.float64)
        rig.body_procedure = (
            f"{rig.reference} mounted at rpy {list(rpy_body_ref_deg)} deg, lever arm "
            f"{list(t_body_ref_m)} m"
        )
    for name, R in rig.R_ref_camera.items():
        rig.R_body_camera[name] = R_body_ref @ R
        rig.t_body_camera_m[name] = R_body_ref @ rig.t_ref_camera_m[name] + t_body_ref
    return rig


def _f(x) -> str:
    return repr(float(x))


def rig_yaml(rig: RigResult, source: str = "") -> str:
    lines = [
        "# Rig calibration written by `lps calibrate --rig`"
        + (f" from {source}" if source else "")
        + " (docs/calibration.md).",
        f"# Body frame: {rig.body_procedure}.",
        f"# Relative poses from {len(rig.shared_views)} shared views, RMS {rig.rms_px:.4f} px.",
        "# Pixel convention: (0, 0) is the centre of the top-left pixel (OpenCV's and ours).",
        "cameras:",
    ]
    for cam in rig.cameras:
        lines += [f"  - name: {cam.name}", f"    model: {cam.model}"]
        if cam.sigma:
            lines.append(
                "    # intrinsics refined with the rig; 1-sigma "
                + ", ".join(f"{n} {v:.3g}" for n, v in cam.sigma.items())
            )
        K, d = cam.K, cam.dist.ravel()
        lines += [
            "    intrinsics:",
            f"      width: {cam.width}",
            f"      height: {cam.height}",
            f"      fx: {_f(K[0, 0])}",
            f"      fy: {_f(K[1, 1])}",
            f"      cx: {_f(K[0, 2])}",
            f"      cy: {_f(K[1, 2])}",
        ]
        coeffs = ", ".join(_f(x) for x in d)
        lines.append(
            f"      distortion: [{coeffs}]" if cam.model == "pinhole" else f"      k: [{coeffs}]"
        )
        if cam.name in rig.sigma_rot_deg:
            sr, st = rig.sigma_rot_deg[cam.name], rig.sigma_t_m[cam.name]
            lines.append(
                f"    # relative to {rig.reference}: 1-sigma rotation "
                + " ".join(f"{x:.3g}" for x in sr)
                + " deg (own axes), translation "
                + " ".join(f"{x:.3g}" for x in st)
                + " m"
            )
        R, t = rig.R_body_camera[cam.name], rig.t_body_camera_m[cam.name]
        rows = ", ".join("[" + ", ".join(_f(x) for x in row) + "]" for row in R)
        lines += [
            f"    R_body_camera: [{rows}]",
            "    t_body_camera_m: [" + ", ".join(_f(x) for x in t) + "]",
        ]
    return "\n".join(lines) + "\n"


def rig_summary(rig: RigResult) -> str:
    lines = [
        f"rig: {len(rig.cameras)} cameras, {len(rig.shared_views)} shared views, "
        f"RMS {rig.rms_px:.4f} px ("
        + ", ".join(f"{n} {v:.4f}" for n, v in rig.rms_px_by_camera.items())
        + f"); body frame: {rig.body_procedure}"
    ]
    for cam in rig.cameras:
        if cam.sigma:
            lines.append(
                f"  {cam.name} intrinsics refined with the rig: "
                + ", ".join(
                    f"{n} {v:.6g} ± {cam.sigma[n]:.2g}"
                    for n, v in zip(_intrinsic_names(cam), _intrinsic_vector(cam), strict=True)
                )
            )
    for name in rig.R_ref_camera:
        if name == rig.reference:
            continue
        rv = np.degrees(_rvec(rig.R_ref_camera[name]))
        t = rig.t_ref_camera_m[name]
        sr, st = rig.sigma_rot_deg[name], rig.sigma_t_m[name]
        lines.append(
            f"  {name} in {rig.reference}: rotation vector ["
            + ", ".join(f"{x:.4f}" for x in rv)
            + "] deg ± ["
            + ", ".join(f"{x:.2g}" for x in sr)
            + "], t ["
            + ", ".join(f"{x:.5f}" for x in t)
            + "] m ± ["
            + ", ".join(f"{x:.2g}" for x in st)
            + f"] ({rig.shared_with_reference[name]} views shared with {rig.reference})"
        )
    return "\n".join(lines)


def _progress(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def run(args: argparse.Namespace) -> int:
    """The CLI for --board-type charuco and --rig (called from lps.calibrate.run)."""
    if args.model not in ("pinhole", "fisheye"):
        raise LpsError(
            f"--model {args.model} with --board-type {args.board_type}"
            + (" --rig" if args.rig else ""),
            "ChArUco and rig calibration fit pinhole or fisheye cameras",
        )
    board = _board(args)
    images_dir = Path(args.images_dir)
    if not args.rig:
        cal = charuco.calibrate(cal_mod.list_images(images_dir), board, args.model, _progress)
        text = cal_mod.rig_yaml(
            cal, args.camera_name, str(images_dir), tuple(args.rpy_body_camera_deg)
        )
        with atomic_write(args.out) as f:
            f.write(text)
        if args.report:
            cal_mod.write_report(cal, Path(args.report), board)
        print(cal_mod.summary(cal))
        print(f"wrote {args.out}" + (f" and {args.report}" if args.report else ""))
        return 0
    models = {}
    for item in args.camera_model:
        name, _, model = item.partition("=")
        if model not in ("pinhole", "fisheye") or not name:
            raise LpsError(
                f"--camera-model {item!r}: expected CAMERA=pinhole|fisheye",
                "e.g. --camera-model rear=fisheye",
            )
        models[name] = model
    rig = calibrate_rig_folder(
        images_dir,
        board,
        args.model,
        models,
        args.reference_camera,
        args.min_shared_views,
        Path(args.intrinsics_from) if args.intrinsics_from else None,
        _progress,
    )
    cameras = rig.cameras
    to_body(
        rig,
        tuple(args.rpy_body_camera_deg),
        tuple(args.t_body_camera_m),
        args.body_board,
        args.board_rpy_body_deg,
        args.board_t_body_m,
    )
    # Everything is computed before anything is written: a failed run leaves the old file.
    text = rig_yaml(rig, str(images_dir))
    with atomic_write(args.out) as f:
        f.write(text)
    reports = []
    if args.report:
        for cam in cameras:
            if cam.cal is not None:
                path = Path(args.report).with_name(f"{Path(args.report).stem}_{cam.name}.png")
                cal_mod.write_report(cam.cal, path, board)
                reports.append(str(path))
    for cam in cameras:
        if cam.cal is not None:
            print(f"{cam.name}: " + cal_mod.summary(cam.cal))
    print(rig_summary(rig))
    print(f"wrote {args.out}" + "".join(f" and {r}" for r in reports))
    return 0
