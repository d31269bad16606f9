"""Step 3 of the package notes: the flexion angles of a finger from its matched markers'
centroids: each marker's direction from the fitted previous joint, then Gauss–Newton on
the image residuals (the centroids less their self-occlusion offsets, ``occlusion``)."""

from __future__ import annotations

import math

from neuromanip.vision.angles.calibration import Calibration


class Fitting(Calibration):
    """Step 3: matched markers → flexion angles, finger by finger."""

    def _sequential_finger(self, f: int, target: list[list[float]]) -> list[float]:
        """Each matched marker's direction from the fitted previous joint (rad, 3 angles;
        0 after the matched ones)."""
        (a, b, c), (d, e, g), (p, q, r) = self._to_plane_rows[f]
        links, lo, hi = self._links_list[f], self._lo[f], self._hi[f]
        theta = [0.0, 0.0, 0.0]
        heading = px = py = 0.0
        for j, (x, y) in enumerate(target):
            w = p * x + q * y + r
            dx, dy = (a * x + b * y + c) / w - px, (d * x + e * y + g) / w - py
            t = (math.atan2(dy, dx) - heading + math.pi) % (2 * math.pi) - math.pi
            t = min(max(t, lo[j]), hi[j])
            theta[j] = t
            heading += t
            px += links[j] * math.cos(heading)
            py += links[j] * math.sin(heading)
        return theta

    def _gauss_newton_finger(
        self, f: int, theta: list[float], target: list[list[float]]
    ) -> list[float]:
        """One Gauss–Newton step for finger f: the angles of its m (≤ 3) matched markers
        minimising Σ |target − x(θ)|², x the projected joint centres; clipped to the
        limits. The others stay. Written out for three unknowns (normal matrix entries
        n_ih, gradient g_i), since it runs a few times per picture."""
        m = len(target)
        (a, b, c), (d, e, g), (p, q, r) = self._to_image_rows[f]
        chain = self._plane_chain(f, theta, m)
        n00 = n01 = n02 = n11 = n12 = n22 = g0 = g1 = g2 = 0.0
        for k, (x, y, px, py) in enumerate(chain):
            w = p * x + q * y + r
            u, v = (a * x + b * y + c) / w, (d * x + e * y + g) / w
            ru, rv = target[k][0] - u, target[k][1] - v
            # d image / d plane point: the homography's Jacobian
            j00, j01 = (a - u * p) / w, (b - u * q) / w
            j10, j11 = (d - v * p) / w, (e - v * q) / w
            # d plane point k / d θ_i = Σ_{m=i..k} L_m (−sin φ_m, cos φ_m): columns i ≤ k
            c0u, c0v = j00 * px + j01 * py, j10 * px + j11 * py
            n00 += c0u * c0u + c0v * c0v
            g0 += c0u * ru + c0v * rv
            if k == 0:
                continue
            dx, dy = px - chain[0][2], py - chain[0][3]
            c1u, c1v = j00 * dx + j01 * dy, j10 * dx + j11 * dy
            n01 += c0u * c1u + c0v * c1v
            n11 += c1u * c1u + c1v * c1v
            g1 += c1u * ru + c1v * rv
            if k == 1:
                continue
            dx, dy = px - chain[1][2], py - chain[1][3]
            c2u, c2v = j00 * dx + j01 * dy, j10 * dx + j11 * dy
            n02 += c0u * c2u + c0v * c2v
            n12 += c1u * c2u + c1v * c2v
            n22 += c2u * c2u + c2v * c2v
            g2 += c2u * ru + c2v * rv
        step = _solve_normal(m, n00, n01, n02, n11, n12, n22, g0, g1, g2)
        lo, hi = self._lo[f], self._hi[f]
        out = list(theta)
        for i in range(m):
            out[i] = min(max(theta[i] + step[i], lo[i]), hi[i])
        return out


def _solve_normal(
    m: int,
    n00: float,
    n01: float,
    n02: float,
    n11: float,
    n12: float,
    n22: float,
    g0: float,
    g1: float,
    g2: float,
) -> tuple[float, ...]:
    """The Gauss–Newton step: (N + 1e-9 I) s = g for the leading m × m block (m ≤ 3) of
    the symmetric normal matrix N, by Cramer's rule."""
    n00, n11, n22 = n00 + 1e-9, n11 + 1e-9, n22 + 1e-9
    if m == 1:
        return (g0 / n00,)
    if m == 2:
        det = n00 * n11 - n01 * n01
        return ((g0 * n11 - n01 * g1) / det, (n00 * g1 - n01 * g0) / det)
    a00, a01, a02 = n11 * n22 - n12 * n12, n02 * n12 - n01 * n22, n01 * n12 - n02 * n11
    det = n00 * a00 + n01 * a01 + n02 * a02
    a11, a12, a22 = n00 * n22 - n02 * n02, n01 * n02 - n00 * n12, n00 * n11 - n01 * n01
    return (
        (a00 * g0 + a01 * g1 + a02 * g2) / det,
        (a01 * g0 + a11 * g1 + a12 * g2) / det,
        (a02 * g0 + a12 * g1 + a22 * g2) / det,
    )
