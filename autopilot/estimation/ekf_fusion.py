"""The EKF's measurement side: the delayed-GPS history, the queue of measurement groups, the
fusions with their gates, and the resets. Owned and driven by ``EkfEstimator`` (ekf.py).

Every measurement group is queued as (kind, arguments) and fused by ``run_one`` on a later tick,
so a tick carries at most one group (two if more than two wait). A group's innovation is taken
when it is fused, moved to the current estimate by the corrections made since its data were
taken: each error state's running sum of corrections (``ErrorStateKF.corrections``) is stored
with the data (baro, heading) or subtracted from what the history stores (GPS), and the difference
is added back. This is exact for the additive states and first order for the attitude.

History: per period, the nominal position and velocity minus the correction sums. A GPS fix of
time t_fix is compared with history(t_fix) + corrections now: the estimate of the fix's time as
the current estimate would have it.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np

from autopilot.estimation.ekf_core import BB, N_STATES, POS, TH, VEL, ErrorStateKF, heading_jacobian
from autopilot.estimation.ekf_records import BARO, CONST_POS, GPS_ALT, GPS_POS, GPS_VEL, MAG, ZUPT, GateBook
from autopilot.estimation.ekf_tuning import EkfTuning
from autopilot.mathutil import wrap_pi

HISTORY = 64  # periods of nominal p, v kept for delayed GPS, at least (256 ms at 250 Hz)
HISTORY_MARGIN = 16  # periods beyond the GPS delay
MAG_RESET_FLOOR_RAD = 0.02  # yaw 1 sigma after a heading reset, at least
# job kinds: indices into Fusion._handlers
JOB_GPS_POS, JOB_GPS_VEL, JOB_BARO, JOB_MAG, JOB_ZUPT, JOB_CONST_POS, JOB_GPS_RESET = range(7)


class Fusion:
    def __init__(self, kf: ErrorStateKF, tuning: EkfTuning, home_alt_m: float, period_us: int) -> None:
        self.kf = kf
        self.tn = tuning
        self.alt0 = home_alt_m
        self.period_us = period_us
        self.gates = GateBook(round(tuning.health_window_s * 1e6))
        self.decl = math.radians(tuning.mag_declination_deg)
        self.incl = math.radians(tuning.mag_inclination_deg)
        # the heading Jacobian at the known earth field, not at the measured one: H taken from the
        # noisy reading correlates with that reading's own noise in the innovation, and E[H y] != 0
        # walks the tilt (about 0.03 rad in a minute of 50 Hz fusion) along the unobservable direction
        ci = math.cos(self.incl)
        self.mag_h = heading_jacobian(ci * math.cos(self.decl), ci * math.sin(self.decl), math.sin(self.incl))
        # the ring covers the GPS delay with a margin at any loop rate (paper 000's exp3 runs at 1 kHz)
        self.history = max(HISTORY, math.ceil(tuning.gps_delay_s * 1e6 / period_us) + HISTORY_MARGIN)
        # set by the estimator every tick
        self.t_us = 0
        self.on_ground = False
        self.last_baro = math.nan

        self.innov = [0.0] * 8  # gps pos 3, gps vel 3, baro, heading
        self.innov_var = [0.0] * 8
        self.reset_counter = 0  # position/velocity resets to GPS (ODOMETRY.reset_counter)
        self.baro_resets = 0
        self.mag_resets = 0
        self.first_gps_aided_us: int | None = None
        self.gps_glitch = False
        self.mag_disturbed_us: int | None = None
        self.const_pos: tuple[float, float] | None = None  # held position of constant-position fusion
        self.const_pos_sd = tuning.const_pos_noise_m

        self._h_t = [0] * self.history
        self._h_pv: list[tuple[float, ...]] = [(0.0,) * 6] * self.history
        self._h_i = -1
        self._h_n = 0
        self._dx = np.zeros(N_STATES)
        self.jobs: deque[tuple[int, tuple[Any, ...]]] = deque()
        self._handlers = (self._gps_pos, self._gps_vel, self._baro, self._mag, self._zupt, self._const_pos,
                          self.reset_to_gps)

    # --- per tick ----------------------------------------------------------------------------

    def record(self, t_us: int) -> None:
        """Store this period's nominal p, v (minus the correction sums) for delayed fusion."""
        kf, c = self.kf, self.kf.corrections
        i = self._h_i = (self._h_i + 1) % self.history
        self._h_t[i] = t_us
        self._h_pv[i] = (kf.pn - c[6], kf.pe - c[7], kf.pd - c[8], kf.vn - c[3], kf.ve - c[4], kf.vd - c[5])
        if self._h_n < self.history:
            self._h_n += 1

    def run_one(self) -> None:
        kind, args = self.jobs.popleft()
        self._handlers[kind](*args)

    def history_at(self, t_us: int) -> tuple[float, ...]:
        """Estimated (p, v) at t_us (the nearest stored period), as the current estimate has it."""
        i = self._h_i
        n = min(max(round((self._h_t[i] - t_us) / self.period_us), 0), self._h_n - 1)
        j = (i - n) % self.history
        while n < self._h_n - 1 and self._h_t[j] > t_us + self.period_us // 2:  # irregular stamps
            n += 1
            j = (i - n) % self.history
        h = self._h_pv[j]
        c = self.kf.corrections
        return (h[0] + c[6], h[1] + c[7], h[2] + c[8], h[3] + c[3], h[4] + c[4], h[5] + c[5])

    # --- fusions -----------------------------------------------------------------------------

    def _fuse_axes(self, first: int, ys: tuple[float, ...], rs: tuple[float, ...]) -> None:
        """Measurements of the consecutive states first.. (H = [0 I 0]): one update, one injection."""
        dx = self._dx
        dx[:] = 0.0
        self.kf.update_block(first, ys, rs, dx)
        self.kf.inject(dx)

    def _gps_pos(self, t_fix: int, n: float, e: float, d: float, *rest: float) -> None:
        r_h, r_v = rest[3], rest[4]
        tn, P, gates, t = self.tn, self.kf.P, self.gates, self.t_us
        h = self.history_at(t_fix)
        yn, ye, yd = n - h[0], e - h[1], d - h[2]
        sn, se, sd = float(P[6, 6]) + r_h, float(P[7, 7]) + r_h, float(P[8, 8]) + r_v
        g = tn.gps_pos_gate
        self.innov[0:3] = yn, ye, yd
        self.innov_var[0:3] = sn, se, sd
        horiz = gates.verdict(GPS_POS, max(abs(yn) / (g * math.sqrt(sn)), abs(ye) / (g * math.sqrt(se))), t)
        vert = gates.verdict(GPS_ALT, abs(yd) / (g * math.sqrt(sd)), t)
        self.gps_glitch = not (horiz and vert)
        if horiz and self.first_gps_aided_us is None:
            self.first_gps_aided_us = t
        if horiz and vert:
            self._fuse_axes(POS, (yn, ye, yd), (r_h, r_h, r_v))
        elif horiz:
            self._fuse_axes(POS, (yn, ye), (r_h, r_h))
        elif vert:
            self._fuse_axes(POS + 2, (yd,), (r_v,))
        reset_us = tn.gps_reset_s * 1e6
        if gates.rejecting_for_us(GPS_POS, t) > reset_us:
            self.reset_to_gps(t_fix, n, e, d, *rest)
        elif gates.rejecting_for_us(GPS_ALT, t) > reset_us:
            self._reset_height(d - h[2] + self.kf.pd, r_v)

    def _gps_vel(self, t_fix: int, n: float, e: float, d: float, vn: float, ve: float, vd: float,
                 r_h: float, r_v: float, r_vh: float, r_vv: float) -> None:
        P = self.kf.P
        h = self.history_at(t_fix)
        yn, ye, yd = vn - h[3], ve - h[4], vd - h[5]
        sn, se, sd = float(P[3, 3]) + r_vh, float(P[4, 4]) + r_vh, float(P[5, 5]) + r_vv
        self.innov[3:6] = yn, ye, yd
        self.innov_var[3:6] = sn, se, sd
        ratio = max(abs(yn) / math.sqrt(sn), abs(ye) / math.sqrt(se), abs(yd) / math.sqrt(sd)) / self.tn.gps_vel_gate
        if self.gates.verdict(GPS_VEL, ratio, self.t_us):
            self._fuse_axes(VEL, (yn, ye, yd), (r_vh, r_vh, r_vv))
            return
        self.gps_glitch = True
        if self.gates.rejecting_for_us(GPS_VEL, self.t_us) > self.tn.gps_reset_s * 1e6:
            kf = self.kf
            kf.reset_block(VEL, (vn + kf.vn - h[3], ve + kf.ve - h[4], vd + kf.vd - h[5]), (r_vh, r_vh, r_vv))
            self.reset_counter += 1
            self.gates.accepted_without_gate(GPS_VEL, self.t_us)

    def reset_to_gps(self, t_fix: int, n: float, e: float, d: float, vn: float, ve: float, vd: float,
                     r_h: float, r_v: float, r_vh: float, r_vv: float) -> None:
        """Position and velocity to the fix, moved to now by the estimate's displacement since; the
        height too, unless this is the first fix and the vehicle rests on the ground at its start."""
        kf = self.kf
        h = self.history_at(t_fix)
        first = self.first_gps_aided_us is None
        kf.reset_block(VEL, (vn + kf.vn - h[3], ve + kf.ve - h[4], vd + kf.vd - h[5]), (r_vh, r_vh, r_vv))
        kf.reset_block(POS, (n + kf.pn - h[0], e + kf.pe - h[1]), (r_h, r_h))
        if not (first and self.on_ground):
            self._reset_height(d + kf.pd - h[2], r_v)
        self.reset_counter += 1
        for src in (GPS_POS, GPS_ALT, GPS_VEL):
            self.gates.accepted_without_gate(src, self.t_us)
        if first:
            self.first_gps_aided_us = self.t_us
        self.gps_glitch = False
        self.const_pos = None

    def _reset_height(self, pd: float, var: float) -> None:
        """Height to a GPS altitude; the baro offset follows so that the baro agrees with it."""
        kf = self.kf
        kf.reset_block(POS + 2, (pd,), (var,))
        if math.isfinite(self.last_baro):
            kf.reset_block(BB, (self.last_baro - (self.alt0 - pd),), (var + self.tn.baro_noise_m**2,))
        self.gates.rejecting_since_us[GPS_ALT] = None

    def _baro(self, y_mean: float, n: int, c_pd: float, c_bb: float) -> None:
        kf, tn = self.kf, self.tn
        c = kf.corrections
        y = y_mean - (-(c[8] - c_pd) + (c[15] - c_bb))  # H = -1 on p_d, +1 on b_b
        r = tn.baro_noise_m**2 / n
        P = kf.P
        s = float(P[8, 8] + P[15, 15] - 2.0 * P[8, 15]) + r
        self.innov[6], self.innov_var[6] = y, s
        if self.gates.verdict(BARO, abs(y) / (tn.baro_gate * math.sqrt(s)), self.t_us):
            dx = self._dx
            dx[:] = 0.0
            kf.update(P[:, BB] - P[:, POS + 2], s, y, dx)
            kf.inject(dx)
        elif self.gates.rejecting_for_us(BARO, self.t_us) > tn.baro_reset_s * 1e6:
            # a step the gate keeps refusing: the baro's new offset from the current height
            kf.reset_block(BB, (kf.bb + y,), (float(P[8, 8]) + r,))
            self.baro_resets += 1
            self.gates.rejecting_since_us[BARO] = None

    def _mag(self, vx: float, vy: float, vz: float, n: int, c0: float, c1: float, c2: float) -> None:
        """Heading from the mean of R m over the window (NED); H: ekf_core.heading_jacobian at the
        known field."""
        kf, tn = self.kf, self.tn
        h2 = vx * vx + vy * vy
        if h2 < 1e-8:
            return
        strength = math.sqrt(h2 + vz * vz)
        disturbed = (abs(strength - tn.mag_field_gauss) > tn.mag_field_tolerance * tn.mag_field_gauss
                     or abs(math.atan2(vz, math.sqrt(h2)) - self.incl) > math.radians(tn.mag_inclination_tolerance_deg))
        hx, hy = self.mag_h
        c = kf.corrections
        y = wrap_pi(self.decl - math.atan2(vy, vx)) - (hx * (c[0] - c0) + hy * (c[1] - c1) + (c[2] - c2))
        ph = kf.P[:, TH:TH + 3] @ np.array((hx, hy, 1.0))
        p0, p1, p2 = ph[0:3].tolist()
        s = hx * p0 + hy * p1 + p2 + tn.mag_noise_gauss**2 / (h2 * n)
        self.innov[7], self.innov_var[7] = y, s
        ratio = abs(y) / (tn.mag_gate * math.sqrt(s))
        if disturbed:
            self.mag_disturbed_us = self.t_us
            ratio = max(ratio, 1.0 + 1e-9)  # refused whatever the heading says
        if self.gates.verdict(MAG, ratio, self.t_us):
            dx = self._dx
            dx[:] = 0.0
            kf.update(ph, s, y, dx)
            kf.inject(dx)
        elif self.on_ground and not disturbed and self.gates.rejecting_for_us(MAG, self.t_us) > tn.mag_reset_s * 1e6:
            # on the ground, an undisturbed field the gate keeps refusing: the heading drifted in the
            # air (GPS lost, dead reckoning), not the compass. In the air the two cannot be told apart
            # (a small disturbance keeps the field's strength), so only a landed vehicle resets its
            # heading to the compass (EKF2 realigns its yaw on the ground likewise): a
            # rotation about down by the innovation, the yaw variance that of the measurement (with a
            # floor for the tilt's share in a tilt-compensated heading).
            dx = self._dx
            dx[:] = 0.0
            dx[2] = y
            kf.inject(dx)
            P = kf.P
            P[2, :] = 0.0
            P[:, 2] = 0.0
            P[2, 2] = tn.mag_noise_gauss**2 / (h2 * n) + MAG_RESET_FLOOR_RAD**2
            self.mag_resets += 1
            self.gates.rejecting_since_us[MAG] = None

    def _zupt(self) -> None:
        kf = self.kf
        r = self.tn.zupt_noise_mps**2
        P = kf.P
        y = (-kf.vn, -kf.ve, -kf.vd)
        ratio = max(abs(y[k]) / math.sqrt(float(P[3 + k, 3 + k]) + r) for k in range(3)) / 5.0
        if self.gates.verdict(ZUPT, ratio, self.t_us):
            self._fuse_axes(VEL, y, (r, r, r))

    def _const_pos(self) -> None:
        held = self.const_pos
        if held is None:
            return
        kf = self.kf
        r = self.const_pos_sd**2
        self.gates.verdict(CONST_POS, 0.0, self.t_us)
        self._fuse_axes(POS, (held[0] - kf.pn, held[1] - kf.pe), (r, r))
