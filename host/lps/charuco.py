"""ChArUco boards for `lps calibrate --board-type charuco`: detection and calibration.

A ChArUco board is a chessboard with an ArUco marker in every white square (OpenCV's
CharucoBoard layout, not the legacy pattern: the top-left square is black, markers 0, 1, ...
fill the white squares row by row). Each detected marker names the squares around it, so every
inner corner found carries its id and a view is usable when only part of the board is in the
image or something covers it — the point of ChArUco.

Method: cv2.aruco.CharucoDetector (OpenCV >= 4.7 API) finds the markers and interpolates the
chessboard corners between them; cv2.cornerSubPix then refines every corner with its
half-window kept inside the pure X-junction around the corner (0.7 x the gap between the corner
and the markers, (1 - marker/square)/2 of the corner spacing; 2 to 11 px): the chessboard path's
0.3 x spacing reaches the markers' edges and biases the corners (0.15 px rms per axis against
0.06 px on the simulator's images). Object points follow the chessboard path's board frame:
corner id k at ((k % cols) s, (k // cols) s, 0), cols = squares_x - 1, the first inner corner
the origin. Calibration takes per-view object points (a partial view has fewer corners):
pinhole with cv2.calibrateCameraExtended, fisheye with cv2.fisheye.calibrate, σ as in
calibrate.py.
Rejections, each with its reason: no markers found; markers whose ids this board does not have
(another dictionary or a bigger board); fewer than MIN_CORNERS corners; an outlier view.
docs/calibration.md.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lps import calibrate as cal_mod
from lps.errors import LpsError

MIN_CORNERS = 8  # a view's pose (6) and some redundancy
DICTIONARIES = [f"DICT_{n}X{n}_{k}" for n in (4, 5, 6, 7) for k in (50, 100, 250, 1000)] + [
    "DICT_ARUCO_ORIGINAL"
]


@dataclass
class CharucoBoard:
    squares_x: int  # squares along a row (OpenCV's CharucoBoard size.width)
    squares_y: int
    square_m: float
    marker_m: float
    dictionary: str = "DICT_4X4_50"

    @property
    def cols(self) -> int:  # inner corners along a row, as the chessboard path's Board
        return self.squares_x - 1

    @property
    def rows(self) -> int:
        return self.squares_y - 1

    @property
    def n_corners(self) -> int:
        return self.cols * self.rows

    @property
    def n_markers(self) -> int:
        return (self.squares_x * self.squares_y) // 2

    def object_points(self, ids: np.ndarray) -> np.ndarray:
        ids = np.asarray(ids, dtype=np.int64).ravel()
        pts = np.stack([ids % self.cols, ids // self.cols, np.zeros(ids.size)], axis=1)
        return (pts * self.square_m).astype(np.float64)

    def check(self) -> None:
        if self.squares_x < 3 or self.squares_y < 3:
            raise LpsError(
                f"--board {self.squares_x}x{self.squares_y}: a ChArUco board needs 3x3 squares",
                "for ChArUco --board counts squares, e.g. --board 10x7",
            )
        if not (0 < self.marker_m < self.square_m):
            raise LpsError(
                f"--marker-m {self.marker_m}: must be between 0 and --square-m {self.square_m}",
                "the marker side in metres, e.g. 0.7 x the square side",
            )
        if self.dictionary not in DICTIONARIES:
            raise LpsError(
                f"--dictionary {self.dictionary!r} is not an ArUco dictionary",
                "one of " + ", ".join(DICTIONARIES),
            )
        size = int(self.dictionary.rsplit("_", 1)[1]) if "X" in self.dictionary else 1024
        if size < self.n_markers:
            raise LpsError(
                f"{self.dictionary} has {size} markers; a {self.squares_x}x{self.squares_y} "
                f"board needs {self.n_markers}",
                "use a larger dictionary (e.g. DICT_4X4_100) or check --board",
            )

    def cv_board(self):
        cv2 = cal_mod._cv2()
        dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))
        return cv2.aruco.CharucoBoard(
            (self.squares_x, self.squares_y), self.square_m, self.marker_m, dictionary
        )

    @property
    def label(self) -> str:
        return (
            f"{self.squares_x}x{self.squares_y}-square ChArUco board ({self.dictionary}, "
            f"{self.square_m} m squares, {self.marker_m} m markers)"
        )


class Detector:
    """One CharucoDetector for a run (building it per image costs as much as detecting)."""

    def __init__(self, board: CharucoBoard):
        cv2 = cal_mod._cv2()
        board.check()
        self.board = board
        self.cv2 = cv2
        self.detector = cv2.aruco.CharucoDetector(board.cv_board())

    def detect(self, gray: np.ndarray) -> tuple[np.ndarray | None, np.ndarray | None, str]:
        """(ids, corners n x 2) of the ChArUco corners in an 8-bit image, or None and why not."""
        cv2, board = self.cv2, self.board
        corners, ids, _, marker_ids = self.detector.detectBoard(gray)
        if marker_ids is None or len(marker_ids) == 0:
            return None, None, "no board found (no ArUco markers)"
        foreign = sorted({int(i) for i in marker_ids.ravel() if i >= board.n_markers})
        if foreign:
            return (
                None,
                None,
                f"markers {foreign[:5]} are not on a {board.squares_x}x{board.squares_y} board "
                f"(ids 0-{board.n_markers - 1}) (hint: check --board, which counts squares for "
                f"ChArUco, and --dictionary)",
            )
        n = 0 if ids is None else len(ids)
        if n < MIN_CORNERS:
            return (
                None,
                None,
                f"too few ChArUco corners: {n} (at least {MIN_CORNERS}; {len(marker_ids)} markers "
                "seen)",
            )
        ids = ids.ravel().astype(np.int64)
        order = np.argsort(ids)
        ids = ids[order]
        pts = corners.reshape(-1, 2)[order].astype(np.float32)
        # Window: the pure X-junction around a corner, clear of the markers, which start
        # (1 - marker/square) / 2 of a square from it along both axes; 0.7 of that distance.
        grid = {int(k): p for k, p in zip(ids, pts, strict=True)}
        spacing = [
            np.linalg.norm(grid[k] - grid[k + 1])
            for k in grid
            if (k + 1) in grid and (k + 1) % board.cols != 0
        ] + [np.linalg.norm(grid[k] - grid[k + board.cols]) for k in grid if k + board.cols in grid]
        clear = 0.5 * (1 - board.marker_m / board.square_m)
        half = int(np.clip(round(0.7 * clear * min(spacing)), 2, 11)) if spacing else 3
        criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-4)
        refined = cv2.cornerSubPix(gray, pts.reshape(-1, 1, 2), (half, half), (-1, -1), criteria)
        return ids, refined.reshape(-1, 2).astype(np.float64), ""


@dataclass
class CharucoCalibration(cal_mod.Calibration):
    ids: list[np.ndarray] = field(default_factory=list)
    object_points: list[np.ndarray] = field(default_factory=list)


def _fisheye_sigma(objs, imgs, K, D, rvecs, tvecs):
    cv2 = cal_mod._cv2()
    n_views, n_in = len(rvecs), 8
    rows, res = [], []
    for v in range(n_views):
        proj, jac = cv2.fisheye.projectPoints(
            objs[v].reshape(-1, 1, 3), rvecs[v], tvecs[v], K, D, 0.0
        )
        res.append((imgs[v] - proj.reshape(-1, 2)).ravel())
        block = np.zeros((jac.shape[0], n_in + 6 * n_views))
        block[:, :n_in] = jac[:, :8]
        block[:, n_in + 6 * v : n_in + 6 * v + 6] = jac[:, 8:14]
        rows.append(block)
    J, r = np.vstack(rows), np.concatenate(res)
    p = J.shape[1]
    cov = float(r @ r) / (r.size - p) * np.linalg.inv(J.T @ J)
    return np.sqrt(np.diag(cov)[:n_in]), p


def project(model: str, obj, rvec, tvec, K, D) -> np.ndarray:
    cv2 = cal_mod._cv2()
    if model == "pinhole":
        proj, _ = cv2.projectPoints(obj, rvec, tvec, K, D)
    else:
        proj, _ = cv2.fisheye.projectPoints(obj.reshape(-1, 1, 3), rvec, tvec, K, D)
    return proj.reshape(-1, 2)


def solve(model: str, paths, ids, objs, imgs, size) -> CharucoCalibration:
    """Calibration from per-view object points (views may see different corners)."""
    cv2 = cal_mod._cv2()
    w, h = size
    crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 200, 1e-12)
    if model == "pinhole":
        rms, K, D, rvecs, tvecs, std_in, _, _ = cv2.calibrateCameraExtended(
            [o.astype(np.float32) for o in objs],
            [p.astype(np.float32).reshape(-1, 1, 2) for p in imgs],
            (w, h),
            None,
            None,
            flags=0,
            criteria=crit,
        )
        D = D.ravel()[:5]
        std, n_params = std_in.ravel()[:9], 9 + 6 * len(imgs)
    else:
        flags = cv2.fisheye.CALIB_RECOMPUTE_EXTRINSIC | cv2.fisheye.CALIB_FIX_SKEW
        try:
            rms, K, D, rvecs, tvecs = cv2.fisheye.calibrate(
                [o.reshape(-1, 1, 3) for o in objs],
                [p.reshape(-1, 1, 2) for p in imgs],
                (w, h),
                np.eye(3),
                np.zeros(4),
                flags=flags,
                criteria=crit,
            )
        except cv2.error as err:
            raise LpsError(
                f"the fisheye calibration did not converge: {err.msg.strip()}",
                "add views with the board nearer the image centre, or drop the worst images",
            ) from err
        D = D.ravel()
        std, n_params = _fisheye_sigma(objs, imgs, K, D, rvecs, tvecs)
    names = cal_mod.PINHOLE_NAMES if model == "pinhole" else cal_mod.FISHEYE_NAMES
    rvecs = [np.asarray(r).ravel() for r in rvecs]
    tvecs = [np.asarray(t).ravel() for t in tvecs]
    per_view = []
    for v in range(len(imgs)):
        e = imgs[v] - project(model, objs[v], rvecs[v], tvecs[v], K, D)
        per_view.append(float(np.sqrt(np.mean(np.sum(e * e, axis=1)))))
    return CharucoCalibration(
        model=model,
        width=w,
        height=h,
        K=K,
        dist=D,
        sigma={n: float(s) for n, s in zip(names, std, strict=True)},
        rms_px=float(rms),
        views=list(paths),
        per_view_rms_px=per_view,
        rvecs=rvecs,
        tvecs=tvecs,
        image_points=list(imgs),
        n_params=n_params,
        ids=list(ids),
        object_points=list(objs),
    )


@dataclass
class ViewDetection:
    path: Path
    ids: np.ndarray | None = None
    corners: np.ndarray | None = None
    reason: str = ""


def detect_all(paths: list[Path], board: CharucoBoard, progress=None):
    """Detections of every image (same size as the first) and the image size."""
    detector = Detector(board)
    out: list[ViewDetection] = []
    size = None
    for k, path, gray, reason in cal_mod.read_gray_images(paths):
        d = ViewDetection(path, reason=reason)
        if gray is not None:
            size = size or (gray.shape[1], gray.shape[0])
            d.ids, d.corners, d.reason = detector.detect(gray)
        out.append(d)
        if progress:
            found = f"{len(d.ids)} corners" if d.ids is not None else d.reason
            progress(f"[{k + 1}/{len(paths)}] {path.name}: {found}")
    return out, size


def calibrate(
    paths: list[Path], board: CharucoBoard, model: str, progress=None
) -> CharucoCalibration:
    """Detects, rejects and calibrates; raises LpsError when too few views remain."""
    if model not in cal_mod.MIN_VIEWS:
        raise LpsError(f"model {model!r} is not calibrated here", "use --model pinhole or fisheye")
    detections, size = detect_all(paths, board, progress)
    return calibrate_detections(detections, size, board, model, len(paths), progress)


def calibrate_detections(detections, size, board, model, n_images, progress=None):
    need = cal_mod.MIN_VIEWS[model]
    used = [d for d in detections if d.ids is not None]
    rejected = [(d.path, d.reason) for d in detections if d.ids is None]

    def too_few(n: int) -> LpsError:
        reasons = "; ".join(f"{p.name}: {r}" for p, r in rejected[:8])
        more = f" (and {len(rejected) - 8} more)" if len(rejected) > 8 else ""
        return LpsError(
            f"only {n} usable views of {n_images} images; a {model} calibration needs at least "
            f"{need}" + (f" — rejected: {reasons}{more}" if rejected else ""),
            f"take {need * 2}+ sharp images of the {board.label}, tilted up to ~40 degrees and "
            "covering the image corners (part of the board may be out of the image); check "
            "--board (squares), --dictionary, --square-m and --marker-m",
        )

    if len(used) < need:
        raise too_few(len(used))
    while True:
        cal = solve(
            model,
            [d.path for d in used],
            [d.ids for d in used],
            [board.object_points(d.ids) for d in used],
            [d.corners for d in used],
            size,
        )
        errs = np.array(cal.per_view_rms_px)
        limit = max(3 * float(np.median(errs)), cal_mod.OUTLIER_FLOOR_PX)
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
        if len(used) < need:
            raise too_few(len(used))
    cal.rejected = rejected
    return cal
