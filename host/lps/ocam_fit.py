"""OCamCalib-compatible calibration of the `ocam` model (Scaramuzza) from checkerboard corners.

The model is lpsd's (firmware/src/camera/ocam.hpp, docs/camera_models.md): a pixel (u, v) (our
convention, 0-based pixel centres) is OCamCalib's (row, column) = (v, u); its offset from the
centre (cu, cv) is the affine image [row - cv; col - cu] = [c d; e 1] [x; y] of a point (x, y)
whose ray in OCamCalib's frame is (x, y, pol(rho)), rho = |(x, y)|, pol = a0 + a2 rho^2 + ...
(a1 = 0, as OCamCalib); in our camera frame (x right, y down, z forward) the ray is
(y, x, -pol(rho)). world2cam solves atan2(pol(rho), rho) = theta for rho by Newton iteration from
a tabulated inverse, as lpsd's `projection: exact` does, so the two agree to ~1e-9 px.

Gauge: a rotation of the sensor about the optical axis ([c d; e 1] times a 2-D rotation, rescaled
so its (2, 2) entry stays 1, with pol rescaled) is exactly a rotation of every ray about the axis,
which the board poses absorb: c, d, e hold only two observable degrees of freedom. The fit holds
e = 0 (`canonical_gauge` maps any model to this form: same rays up to that rotation).

Method (Scaramuzza, Martinelli, Siegwart, ICVS 2006 / IROS 2006):
1. Per view, with the centre at the image centre and no affine: the third row of
   m x (R [X Y 0]^T + t) = 0, m = (x, y, pol(rho)), is linear in r11 r12 r21 r22 t1 t2 (SVD null
   vector); r31, r32 and the scale follow from the orthonormality of R's columns (two sign
   branches, the one whose rays point at the board's side and whose second stage fits best).
2. All views: the first two rows are linear in the polynomial coefficients and each view's t3
   (linear least squares, the polynomial in rho / rho_s so its columns are balanced).
3. Levenberg-Marquardt over the centre, c, d, the polynomial and every view's pose (rotation
   vector, translation), minimising the re-projection error in pixels; the Jacobian by central
   differences (each pose column perturbs every view's pose at once: views are independent).
Sigma of each parameter: s^2 (J^T J)^-1 over intrinsics and poses, s^2 = SSR / (2n - p), as
lps calibrate's fisheye path. invpol (OCamCalib's world2cam polynomial) is fitted as its
findinvpoly does, for calib_results.txt and the rig file (lpsd only uses it to start Newton).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lps.errors import LpsError

# Our camera frame <-> OCamCalib's: a proper rotation that is its own inverse.
S = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


@dataclass
class OcamModel:
    width: int
    height: int
    centre: tuple[float, float]  # (u, v), our convention
    c: float
    d: float
    e: float
    pol: np.ndarray  # a0, a1, a2, ... (a1 = 0 from the fit)

    def _affine_inv(self, pixels: np.ndarray) -> np.ndarray:
        """OCamCalib's (x, y) of our pixels (n x 2)."""
        du = pixels[:, 0] - self.centre[0]
        dv = pixels[:, 1] - self.centre[1]
        det = self.c - self.d * self.e
        return np.stack([(dv - self.d * du) / det, (self.c * du - self.e * dv) / det], axis=1)

    def cam2world(self, pixels: np.ndarray) -> np.ndarray:
        """Unit rays in our camera frame of pixels (n x 2)."""
        xy = self._affine_inv(np.asarray(pixels, float).reshape(-1, 2))
        z = np.polynomial.polynomial.polyval(np.hypot(xy[:, 0], xy[:, 1]), self.pol)
        rays = np.stack([xy[:, 1], xy[:, 0], -z], axis=1)
        return rays / np.linalg.norm(rays, axis=1, keepdims=True)

    def corner_radius(self) -> float:
        """The largest rho over the image corners (lpsd's default domain)."""
        corners = np.array(
            [[u, v] for u in (-0.5, self.width - 0.5) for v in (-0.5, self.height - 0.5)]
        )
        xy = self._affine_inv(corners)
        return float(np.max(np.hypot(xy[:, 0], xy[:, 1])))

    def domain(self, r_max: float | None = None) -> float:
        """lpsd's rho domain end: r_max (default the corner radius) cut where the ray angle
        atan2(pol(rho), rho) stops being monotonic."""
        r_max = self.corner_radius() if r_max is None else r_max
        r = np.linspace(0.0, r_max, 20001)
        p = np.polynomial.polynomial.polyval(r, self.pol)
        dp = np.polynomial.polynomial.polyval(r, np.polynomial.polynomial.polyder(self.pol))
        slope = (dp * r - p) / (r * r + p * p)
        sense = np.sign(slope[0])
        bad = np.nonzero(~(sense * slope > 1e-12))[0]
        return float(r[bad[0] - 1]) if bad.size else float(r_max)

    def world2cam(self, points: np.ndarray, r_max: float | None = None) -> np.ndarray:
        """Pixels (n x 2) of camera-frame points (n x 3) by exact root-finding; NaN where the
        ray's angle lies outside the polynomial's monotonic range [0, r_max] (default twice the
        image-corner radius, beyond lpsd's domain, so that fit steps near the edge stay finite)."""
        pts = np.asarray(points, float).reshape(-1, 3)
        o = pts @ S.T
        norm = np.hypot(o[:, 0], o[:, 1])
        theta = np.arctan2(o[:, 2], norm)
        r_end = self.domain(r_max if r_max is not None else 2.0 * self.corner_radius())
        r_tab = np.linspace(0.0, r_end, 4001)
        ang = np.arctan2(np.polynomial.polynomial.polyval(r_tab, self.pol), r_tab)
        if ang[-1] < ang[0]:
            r0 = np.interp(theta, ang[::-1], r_tab[::-1], left=np.nan, right=np.nan)
        else:
            r0 = np.interp(theta, ang, r_tab, left=np.nan, right=np.nan)
        # Newton on g(r) = norm pol(r) - o_z r (the angle equation times |o| cos theta).
        dpol = np.polynomial.polynomial.polyder(self.pol)
        r = r0
        for _ in range(30):
            g = norm * np.polynomial.polynomial.polyval(r, self.pol) - o[:, 2] * r
            dg = norm * np.polynomial.polynomial.polyval(r, dpol) - o[:, 2]
            step = g / dg
            r = r - step
            if np.all(~np.isfinite(step) | (np.abs(step) < 1e-13 * (1 + np.abs(r)))):
                break
        with np.errstate(invalid="ignore", divide="ignore"):
            q = np.where(norm > 0, r / norm, 0.0)
        x, y = o[:, 0] * q, o[:, 1] * q
        u = self.e * x + y + self.centre[0]
        v = self.c * x + self.d * y + self.centre[1]
        return np.stack([u, v], axis=1)

    def invpol(self, max_error_px: float = 0.01, max_degree: int = 20) -> tuple[np.ndarray, float]:
        """OCamCalib's findinvpoly over lpsd's domain: the lowest-degree rho(theta) whose largest
        error is below max_error_px; returns (coefficients theta^0.., largest error px)."""
        r = np.linspace(0.0, self.domain(), 1000)
        theta = np.arctan2(np.polynomial.polynomial.polyval(r, self.pol), r)
        best, best_err = None, math.inf
        for degree in range(1, max_degree + 1):
            A = np.vander(theta, degree + 1, increasing=True)
            coef = np.linalg.lstsq(A, r, rcond=None)[0]
            err = float(np.max(np.abs(A @ coef - r)))
            if math.isfinite(err) and err < best_err:
                best, best_err = coef, err
            if best_err < max_error_px:
                break
        return best, best_err


def canonical_gauge(m: OcamModel) -> OcamModel:
    """The same camera with e = 0: [c d; e 1] = s [c' d'; 0 1] Q (Q a 2-D rotation, s =
    sqrt(1 + e^2)), pol'(rho) = s pol(rho / s). Its rays are the original's turned about the
    optical axis (which board poses absorb), so fits are compared with the truth in this form."""
    s2 = 1.0 + m.e * m.e
    s = math.sqrt(s2)
    pol = np.array([a * s ** (1 - k) for k, a in enumerate(m.pol)])
    return OcamModel(
        m.width, m.height, m.centre, (m.c - m.d * m.e) / s2, (m.c * m.e + m.d) / s2, 0.0, pol
    )


def rodrigues(rvecs: np.ndarray) -> np.ndarray:
    """Rotation matrices (k x 3 x 3) of rotation vectors (k x 3)."""
    rv = np.asarray(rvecs, float).reshape(-1, 3)
    a = np.linalg.norm(rv, axis=1)
    k = np.where(a[:, None] > 0, rv / np.where(a > 0, a, 1)[:, None], 0.0)
    K = np.zeros((len(rv), 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -k[:, 2], k[:, 1], -k[:, 0]
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = k[:, 2], -k[:, 1], k[:, 0]
    s, c = np.sin(a)[:, None, None], np.cos(a)[:, None, None]
    return np.eye(3) + s * K + (1 - c) * (K @ K)


def rotation_vector(R: np.ndarray) -> np.ndarray:
    import cv2

    return cv2.Rodrigues(np.asarray(R, float))[0].ravel()


# ---------------------------------------------------------------------------- linear estimate


def _linear_views(obj: np.ndarray, points: list[np.ndarray], centre, degree: int, rho_s: float):
    """Steps 1 and 2: poses (our frame) and pol from the centre, with no affine."""
    X, Y = obj[:, 0], obj[:, 1]
    cands = []  # per view: list of (r11 r12 r21 r22 t1 t2 r31 r32) candidates in OCamCalib's frame
    for img in points:
        x = img[:, 1] - centre[1]  # row offset
        y = img[:, 0] - centre[0]  # column offset
        M = np.stack([-y * X, -y * Y, x * X, x * Y, -y, x], axis=1)
        h = np.linalg.svd(M)[2][-1]
        r11, r12, r21, r22, t1, t2 = h
        px, py = r11 * X + r12 * Y + t1, r21 * X + r22 * Y + t2
        if np.sum(x * px + y * py) < 0:  # the rays must point towards the board's side
            h = -h
            r11, r12, r21, r22, t1, t2 = h
        a_ = (r12**2 + r22**2) - (r11**2 + r21**2)
        b_ = r11 * r12 + r21 * r22
        z1 = 0.5 * (a_ + math.sqrt(a_ * a_ + 4 * b_ * b_))
        z2 = max(z1 - a_, 0.0)
        view = []
        for sign in (1.0, -1.0):
            r31 = sign * math.sqrt(max(z1, 0.0))
            r32 = -b_ / r31 if abs(r31) > 1e-12 else sign * math.sqrt(z2)
            lam = 1.0 / math.sqrt(r11**2 + r21**2 + r31**2)
            view.append(np.array([r11, r12, r21, r22, t1, t2, r31, r32]) * lam)
        cands.append(view)
    powers = [0] + list(range(2, degree + 1))

    def stage2(views, choice):
        rows, rhs = [], []
        n = len(views)
        for k, (img, cand) in enumerate(zip(views, choice, strict=True)):
            r11, r12, r21, r22, t1, t2, r31, r32 = cand
            x = img[:, 1] - centre[1]
            y = img[:, 0] - centre[0]
            rho = np.hypot(x, y) / rho_s
            A = r21 * X + r22 * Y + t2
            B = r11 * X + r12 * Y + t1
            C = r31 * X + r32 * Y
            P = np.stack([rho_s * rho**p for p in powers], axis=1)
            T = np.zeros((len(x), n))
            T[:, k] = 1.0
            rows += [
                np.hstack([-A[:, None] * P, y[:, None] * T]),
                np.hstack([B[:, None] * P, -x[:, None] * T]),
            ]
            rhs += [-y * C, x * C]
        A = np.vstack(rows)
        b = np.concatenate(rhs)
        sol, *_ = np.linalg.lstsq(A, b, rcond=None)
        res = A @ sol - b
        return sol, float(res @ res)

    # The branch of each view: first the better single-view fit, then flips of one view at a
    # time while the joint fit improves (a single near-frontal view hardly tells the branches
    # apart, a wrong one elsewhere spoils the shared polynomial).
    pick = []
    for img, view in zip(points, cands, strict=True):
        pick.append(int(np.argmin([stage2([img], [c])[1] for c in view])))
    best = stage2(points, [v[k] for v, k in zip(cands, pick, strict=True)])[1]
    for _ in range(3):
        changed = False
        for i in range(len(points)):
            pick[i] ^= 1
            err = stage2(points, [v[k] for v, k in zip(cands, pick, strict=True)])[1]
            if err < best:
                best, changed = err, True
            else:
                pick[i] ^= 1
        if not changed:
            break
    choice = [v[k] for v, k in zip(cands, pick, strict=True)]
    sol, _ = stage2(points, choice)
    if sol[0] > 0:
        # The equations hold as well for the board mirrored through the sensor plane with -pol;
        # lpsd's (and the thesis') convention is a0 < 0: the centre pixel looks along +z.
        sol = -sol
        choice = [np.concatenate([c[:6], -c[6:]]) for c in choice]
    b = sol[: len(powers)]
    pol = np.zeros(degree + 1)
    for p, bk in zip(powers, b, strict=True):
        pol[p] = bk * rho_s ** (1 - p)
    rvecs, tvecs = [], []
    for k, cand in enumerate(choice):
        r11, r12, r21, r22, t1, t2, r31, r32 = cand
        r1 = np.array([r11, r21, r31])
        r2 = np.array([r12, r22, r32])
        R = np.stack([r1, r2, np.cross(r1, r2)], axis=1)
        U, _, Vt = np.linalg.svd(R)
        R = U @ np.diag([1, 1, np.linalg.det(U @ Vt)]) @ Vt
        t = np.array([t1, t2, sol[len(powers) + k]])
        rvecs.append(rotation_vector(S @ R))
        tvecs.append(S @ t)
    return pol, rvecs, tvecs


# ---------------------------------------------------------------------------- refinement


@dataclass
class _Layout:
    width: int
    height: int
    degree: int
    rho_s: float
    n_views: int

    @property
    def powers(self) -> list[int]:
        return [0] + list(range(2, self.degree + 1))

    @property
    def n_in(self) -> int:
        return 4 + len(self.powers)  # cu cv c d + pol

    def model(self, x: np.ndarray) -> OcamModel:
        pol = np.zeros(self.degree + 1)
        for j, p in enumerate(self.powers):
            pol[p] = x[4 + j] * self.rho_s ** (1 - p)
        return OcamModel(self.width, self.height, (x[0], x[1]), x[2], x[3], 0.0, pol)

    def pack(self, m: OcamModel, rvecs, tvecs) -> np.ndarray:
        b = [m.pol[p] * self.rho_s ** (p - 1) for p in self.powers]
        poses = np.hstack([np.concatenate([r, t]) for r, t in zip(rvecs, tvecs, strict=True)])
        return np.concatenate([[m.centre[0], m.centre[1], m.c, m.d], b, poses])


def _project_all(lay: _Layout, x: np.ndarray, obj: np.ndarray) -> np.ndarray:
    m = lay.model(x)
    poses = x[lay.n_in :].reshape(lay.n_views, 6)
    R = rodrigues(poses[:, :3])
    P = np.einsum("vij,nj->vni", R, obj) + poses[:, None, 3:]
    return m.world2cam(P.reshape(-1, 3)).reshape(lay.n_views, -1, 2)


def _residuals(lay, x, obj, img) -> np.ndarray:
    r = (_project_all(lay, x, obj) - img).ravel()
    return np.where(np.isfinite(r), r, 1e3)  # a corner off the model's domain: a large error


def _jacobian(lay, x, obj, img) -> np.ndarray:
    n_res = img.size
    per_view = img[0].size
    J = np.zeros((n_res, x.size))
    for j in range(lay.n_in):
        h = 1e-6 * (1 + abs(x[j]))
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        J[:, j] = (_residuals(lay, xp, obj, img) - _residuals(lay, xm, obj, img)) / (2 * h)
    for k in range(6):
        cols = lay.n_in + 6 * np.arange(lay.n_views) + k
        h = 1e-6 * (1 + np.abs(x[cols]))
        xp, xm = x.copy(), x.copy()
        xp[cols] += h
        xm[cols] -= h
        d = (_residuals(lay, xp, obj, img) - _residuals(lay, xm, obj, img)).reshape(
            lay.n_views, per_view
        )
        for v in range(lay.n_views):
            J[v * per_view : (v + 1) * per_view, cols[v]] = d[v] / (2 * h[v])
    return J


def _levenberg_marquardt(lay, x, obj, img, max_iter=100):
    r = _residuals(lay, x, obj, img)
    cost = float(r @ r)
    lam = 1e-3
    for _ in range(max_iter):
        J = _jacobian(lay, x, obj, img)
        A = J.T @ J
        g = J.T @ r
        improved = False
        for _ in range(20):
            D = np.diag(np.maximum(np.diag(A), 1e-12))
            try:
                step = np.linalg.solve(A + lam * D, -g)
            except np.linalg.LinAlgError:
                lam *= 10
                continue
            x_new = x + step
            r_new = _residuals(lay, x_new, obj, img)
            cost_new = float(r_new @ r_new)
            if cost_new < cost:
                improved = True
                rel = (cost - cost_new) / max(cost, 1e-300)
                x, r, cost = x_new, r_new, cost_new
                lam = max(lam / 10, 1e-12)
                break
            lam *= 10
        if not improved or rel < 1e-12 or np.max(np.abs(step)) < 1e-12:
            break
    return x, r


@dataclass
class OcamCalibration:
    """Duck-types lps.calibrate.Calibration (values, sigma, rms, views, per-view errors)."""

    model_fit: OcamModel
    width: int
    height: int
    sigma: dict[str, float]
    rms_px: float
    views: list[Path]
    per_view_rms_px: list[float]
    rvecs: list[np.ndarray]
    tvecs: list[np.ndarray]
    image_points: list[np.ndarray]
    invpol: np.ndarray
    invpol_error_px: float
    rejected: list[tuple[Path, str]] = field(default_factory=list)
    n_params: int = 0
    model: str = "ocam"

    @property
    def values(self) -> dict[str, float]:
        m = self.model_fit
        out = {"cu": m.centre[0], "cv": m.centre[1], "c": m.c, "d": m.d}
        for k, a in enumerate(m.pol):
            if k != 1:
                out[f"a{k}"] = float(a)
        return {k: float(v) for k, v in out.items()}


def param_names(degree: int) -> list[str]:
    return ["cu", "cv", "c", "d"] + ["a0"] + [f"a{k}" for k in range(2, degree + 1)]


def solve(
    obj: np.ndarray, paths, points: list[np.ndarray], size, degree: int = 4
) -> OcamCalibration:
    """The fit of the module docstring for corners `points` (n x 2 each, our pixels) of the
    board points `obj` (n x 3, z = 0)."""
    if not 2 <= degree <= 12:
        raise LpsError(f"--ocam-degree {degree}: must be 2..12", "OCamCalib uses 4 (the thesis')")
    w, h = size
    img = np.stack([np.asarray(p, float) for p in points])
    centre = (0.5 * (w - 1), 0.5 * (h - 1))
    rho_s = 0.5 * math.hypot(w, h)
    pol, rvecs, tvecs = _linear_views(obj, list(img), centre, degree, rho_s)
    if not np.all(np.isfinite(pol)) or pol[0] == 0:
        raise LpsError(
            "the ocam linear estimate failed (no finite polynomial)",
            "check --board; give views of the whole board at several distances and tilts",
        )
    lay = _Layout(w, h, degree, rho_s, len(points))
    x0 = lay.pack(OcamModel(w, h, centre, 1.0, 0.0, 0.0, pol), rvecs, tvecs)
    x, r = _levenberg_marquardt(lay, x0, obj, img)
    proj = _project_all(lay, x, obj)
    if not np.all(np.isfinite(proj)):
        raise LpsError(
            "the ocam calibration did not converge: corners fall outside the fitted model",
            "add views nearer the image centre, or try another --ocam-degree",
        )
    J = _jacobian(lay, x, obj, img)
    p = x.size
    s2 = float(r @ r) / (r.size - p)
    cov = s2 * np.linalg.pinv(J.T @ J)
    sd = np.sqrt(np.abs(np.diag(cov)))
    names = param_names(degree)
    sigma = {}
    for j, name in enumerate(names):
        if j < 4:
            sigma[name] = float(sd[j])
        else:
            power = lay.powers[j - 4]
            sigma[name] = float(sd[j] * rho_s ** (1 - power))
    m = lay.model(x)
    err = proj - img
    per_view = [float(np.sqrt(np.mean(np.sum(e * e, axis=1)))) for e in err]
    rms = float(np.sqrt(np.mean(np.sum(err.reshape(-1, 2) ** 2, axis=1))))
    poses = x[lay.n_in :].reshape(len(points), 6)
    inv, inv_err = m.invpol()
    return OcamCalibration(
        model_fit=m,
        width=w,
        height=h,
        sigma=sigma,
        rms_px=rms,
        views=list(paths),
        per_view_rms_px=per_view,
        rvecs=[pp[:3].copy() for pp in poses],
        tvecs=[pp[3:].copy() for pp in poses],
        image_points=list(img),
        invpol=inv,
        invpol_error_px=inv_err,
        n_params=p,
    )


def _f(x: float) -> str:
    return repr(float(x))


def intrinsics_yaml_lines(cal: OcamCalibration, indent: str = "      ") -> list[str]:
    """The rig file's ocam `intrinsics` keys (rig_config.cpp's ocam_inline)."""
    m = cal.model_fit
    return [
        f"{indent}width: {cal.width}",
        f"{indent}height: {cal.height}",
        f"{indent}centre_px: [{_f(m.centre[0])}, {_f(m.centre[1])}]",
        f"{indent}# e = 0: a turn of the sensor about the axis is a turn of the board poses",
        f"{indent}affine: [{_f(m.c)}, {_f(m.d)}, {_f(m.e)}]",
        f"{indent}pol: [{', '.join(_f(a) for a in m.pol)}]",
        f"{indent}invpol: [{', '.join(_f(a) for a in cal.invpol)}]",
    ]


def calib_results_txt(cal: OcamCalibration) -> str:
    """OCamCalib's calib_results.txt (lpsd's ocam_calib_file.cpp format, 0-based centre)."""
    m = cal.model_fit
    g = lambda a: f"{float(a):.17g}"  # noqa: E731
    return (
        "#polynomial coefficients for the DIRECT mapping function (ocam_model.ss in MATLAB). "
        "These are used by cam2world\n\n"
        f"{len(m.pol)} " + " ".join(g(a) for a in m.pol) + "\n\n"
        "#polynomial coefficients for the inverse mapping function (ocam_model.invpol in MATLAB). "
        "These are used by world2cam\n\n"
        f"{len(cal.invpol)} " + " ".join(g(a) for a in cal.invpol) + "\n\n"
        '#center: "row" and "column", starting from 0 (C convention)\n\n'
        f"{g(m.centre[1])} {g(m.centre[0])}\n\n"
        '#affine parameters "c", "d", "e"\n\n'
        f"{g(m.c)} {g(m.d)} {g(m.e)}\n\n"
        '#image size: "height" and "width"\n\n'
        f"{cal.height} {cal.width}\n\n"
    )


def tilt_homography(centre, tilt_deg, camera_focal_px: float) -> np.ndarray:
    """H (real pixel -> aligned pixel) of lps-sim-board's --mirror-tilt-deg truth model
    (firmware/src/sim/tilted_mirror_camera.hpp), for tests and the benchmark."""
    K = np.array([[camera_focal_px, 0, centre[0]], [0, camera_focal_px, centre[1]], [0, 0, 1.0]])
    tilt = np.radians([tilt_deg[0], tilt_deg[1], 0.0])
    return K @ rodrigues(tilt)[0] @ np.linalg.inv(K)


def ray_bias_deg(fit: OcamModel, true_rays: np.ndarray, pixels: np.ndarray) -> tuple[float, float]:
    """RMS and largest angle (degrees) between the fit's rays and the true rays of `pixels`,
    after the best rotation between the two (a rotation is unobservable from boards)."""
    a = fit.cam2world(pixels)
    b = np.asarray(true_rays, float)
    U, _, Vt = np.linalg.svd(b.T @ a)
    R = U @ np.diag([1, 1, np.linalg.det(U @ Vt)]) @ Vt  # b ~ R a
    cosang = np.clip(np.sum((a @ R.T) * b, axis=1), -1, 1)
    ang = np.degrees(np.arccos(cosang))
    return float(np.sqrt(np.mean(ang**2))), float(np.max(ang))
