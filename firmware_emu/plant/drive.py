"""A DC motor with its gearbox and load, integrated exactly and evaluated lazily.

Model (all quantities referred to the motor shaft, SI units)::

    L di/dt = V - R i - Ke w
    J dw/dt = Kt i - B w - (Tc sign(w) + G(sign w))         dtheta/dt = w

``V`` is the bridge voltage (piecewise constant: it changes only when :meth:`DcDrive.set_voltage`
is called), ``J``/``B`` the total inertia and viscous friction, ``Tc`` the kinetic Coulomb
friction, and ``G(+1)``/``G(-1)`` a constant load torque (gravity on the z screw) whose value may
depend on the direction of motion (screw and gear losses depend on the direction of power flow).
At ``w = 0`` the shaft sticks while ``Kt i`` lies inside the static band
``[G(-1) - Ts, G(+1) + Ts]`` (``Ts`` >= ``Tc`` the static friction); an end stop blocks one
direction.  Between switching instants the system is linear with constant input, and it is
solved in closed form (the 2x2 matrix exponential by its eigenvalues, the angle by
``A^-1 (Phi - I)``): there is no integration error, only rounding.  Switching instants (the
shaft reaching zero speed, breaking away, hitting an end stop) are located inside each step
from the closed form: the speed has at most one extremum per step (found analytically), so
each monotone piece is searched for its zero by bracketing -- no stop is missed.

Pattern independence: states are *committed* only on a fixed absolute grid (multiples of
``grid_step_ps`` from t = 0) and at input changes.  A query at time t evaluates the closed form
from the last commit at or before t and commits nothing in between, so the trajectory -- and
every query result -- is identical however often and wherever the plant is queried.  Inputs
must arrive in time order and not behind a query already answered (causality, checked).

Reflection of the load to the motor shaft (gearbox ratio N, efficiency eta), a modelling choice
made here once: load inertia and viscous friction are divided by N^2 eta and load Coulomb
friction by N eta (as if the motor always drives the load); a constant load torque T (gravity)
is divided by N eta when it opposes the motion and multiplied by eta / N when it aids it.
Backlash is kinematic lost motion (a play operator between the motor angle / N and the output
angle); the load stays coupled to the motor's dynamics.

This module knows nothing about the CPU, the board or the host.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

from .config import GearboxConfig, MotorConfig, PlantConfig, ScrewConfig, WheelConfig
from .encoder import QuadratureEncoder
from .errors import PlantError

__all__ = [
    "DriveParams", "DriveState", "DcDrive", "WheelDrive", "ScrewDrive",
    "wheel_drive_params", "screw_drive_params", "reflect_constant_torque",
]

_INF = math.inf
_ZERO, _LIMIT = 1, 2  # switching events found inside a moving segment
_MAX_SWITCHES = 64  # per evaluated interval; more means a solver bug, not physics
_PHI_TABLE_SIZE = 1024  # step lengths remembered per drive (the table restarts when full)
_SS_TABLE_SIZE = 1024  # voltages remembered per drive (likewise)


@dataclass(frozen=True)
class DriveParams:
    """The lumped model of one drive, referred to the motor shaft (SI units).

    ``load_torque_pos_Nm`` / ``load_torque_neg_Nm`` are the constant load torques acting
    against the + direction while the shaft turns in the + / - direction (``G(+1)``, ``G(-1)``,
    with ``G(+1) >= G(-1)``).  ``motor_angle_min_rad`` / ``max`` are end stops (``+-inf``: none).
    """

    resistance_ohm: float
    inductance_H: float
    torque_constant_Nm_per_A: float
    back_emf_constant_V_s_per_rad: float
    inertia_kg_m2: float
    viscous_Nm_s_per_rad: float
    coulomb_Nm: float
    static_Nm: float
    load_torque_pos_Nm: float = 0.0
    load_torque_neg_Nm: float = 0.0
    ratio: float = 1.0
    backlash_rad: float = 0.0
    motor_angle_min_rad: float = -_INF
    motor_angle_max_rad: float = _INF

    def __post_init__(self) -> None:
        for name in ("resistance_ohm", "inductance_H", "torque_constant_Nm_per_A",
                     "back_emf_constant_V_s_per_rad", "inertia_kg_m2", "ratio"):
            if not getattr(self, name) > 0:
                raise PlantError(f"DriveParams.{name} = {getattr(self, name)!r}: must be > 0")
        for name in ("viscous_Nm_s_per_rad", "coulomb_Nm", "backlash_rad"):
            if not getattr(self, name) >= 0:
                raise PlantError(f"DriveParams.{name} = {getattr(self, name)!r}: must be >= 0")
        if not self.static_Nm >= self.coulomb_Nm:
            raise PlantError(f"DriveParams.static_Nm = {self.static_Nm!r}: must be >= "
                             f"coulomb_Nm ({self.coulomb_Nm})")
        if not self.load_torque_pos_Nm >= self.load_torque_neg_Nm:
            raise PlantError("DriveParams: load_torque_pos_Nm must be >= load_torque_neg_Nm")
        if not self.motor_angle_min_rad <= 0.0 <= self.motor_angle_max_rad:
            raise PlantError("DriveParams: the start angle 0 must lie within the end stops")

    def steady_speed_rad_s(self, volts: float) -> float:
        """Analytic steady speed for a constant voltage, reached from rest (0 if the static
        band holds the shaft; a shaft already turning may keep turning at torques between the
        kinetic and the static level, which this from-rest answer ignores)."""
        kt, ke, r, b = (self.torque_constant_Nm_per_A, self.back_emf_constant_V_s_per_rad,
                        self.resistance_ohm, self.viscous_Nm_s_per_rad)
        stall_torque = kt * volts / r
        for s, g in ((1, self.load_torque_pos_Nm), (-1, self.load_torque_neg_Nm)):
            w = (kt * volts - r * (s * self.coulomb_Nm + g)) / (kt * ke + r * b)
            if s * w > 0 and s * (stall_torque - g) > self.static_Nm:
                return w
        return 0.0


def reflect_constant_torque(torque_out_Nm: float, direction: int, ratio: float,
                            efficiency: float) -> float:
    """A constant output-side torque (acting against +) seen at the motor while turning in
    ``direction``: divided by ``ratio * efficiency`` when it opposes the motion (the motor
    supplies the power), multiplied by ``efficiency / ratio`` when it aids it."""
    if direction * torque_out_Nm > 0:
        return torque_out_Nm / (ratio * efficiency)
    return torque_out_Nm * efficiency / ratio


def _motor_side(motor: MotorConfig, gear: GearboxConfig, j_out: float, b_out: float,
                tc_out: float, ts_out: float, g_pos_out: float, g_neg_out: float,
                angle_min_out: float = -_INF, angle_max_out: float = _INF) -> DriveParams:
    n, eta = gear.ratio, gear.efficiency
    half = gear.backlash_rad / 2
    return DriveParams(
        resistance_ohm=motor.resistance_ohm,
        inductance_H=motor.inductance_H,
        torque_constant_Nm_per_A=motor.torque_constant_Nm_per_A,
        back_emf_constant_V_s_per_rad=motor.back_emf_constant_V_s_per_rad,
        inertia_kg_m2=motor.rotor_inertia_kg_m2 + gear.inertia_kg_m2 + j_out / (n * n * eta),
        viscous_Nm_s_per_rad=motor.viscous_friction_Nm_s_per_rad + b_out / (n * n * eta),
        coulomb_Nm=motor.coulomb_friction_Nm + tc_out / (n * eta),
        static_Nm=motor.static_friction_Nm + ts_out / (n * eta),
        load_torque_pos_Nm=reflect_constant_torque(g_pos_out, 1, n, eta),
        load_torque_neg_Nm=reflect_constant_torque(g_neg_out, -1, n, eta),
        ratio=n,
        backlash_rad=gear.backlash_rad,
        # The load can only reach an end stop by being pushed from the far side of the play,
        # so the motor is blocked half the backlash beyond the stop.
        motor_angle_min_rad=n * (angle_min_out - half),
        motor_angle_max_rad=n * (angle_max_out + half),
    )


def wheel_drive_params(motor: MotorConfig, gear: GearboxConfig, wheel: WheelConfig,
                       gravity_m_s2: float) -> DriveParams:
    """A wheel of the mobile base: the wheel's inertia plus its mass share at the rim
    (``m r^2``); rolling resistance ``c_rr m g r`` as Coulomb friction at the wheel."""
    r = wheel.radius_m
    rolling = wheel.rolling_resistance_coeff * wheel.mass_share_kg * gravity_m_s2 * r
    return _motor_side(motor, gear, j_out=wheel.inertia_kg_m2 + wheel.mass_share_kg * r * r,
                       b_out=wheel.bearing_viscous_Nm_s_per_rad, tc_out=rolling,
                       ts_out=rolling, g_pos_out=0.0, g_neg_out=0.0)


def screw_drive_params(motor: MotorConfig, gear: GearboxConfig, screw: ScrewConfig,
                       gravity_m_s2: float) -> DriveParams:
    """The z screw: raising torque ``F r_m tan(lead + phi)``, lowering ``F r_m tan(lead - phi)``
    (negative for a self-locking screw: the motor must drive it down), ``F = m g``; the load
    mass appears as inertia ``m (lead / 2 pi)^2`` at the screw; travel limits are end stops."""
    lam = screw.lead_angle_rad
    phi = math.atan(screw.friction_coefficient)
    force = screw.load_mass_kg * gravity_m_s2
    r_m = screw.mean_diameter_m / 2
    per_rad = screw.lead_m_per_rev / (2 * math.pi)
    return _motor_side(motor, gear, j_out=screw.inertia_kg_m2 + screw.load_mass_kg * per_rad ** 2,
                       b_out=0.0, tc_out=0.0, ts_out=0.0,
                       g_pos_out=force * r_m * math.tan(lam + phi),
                       g_neg_out=force * r_m * math.tan(lam - phi),
                       angle_min_out=(screw.travel_min_m - screw.start_m) / per_rad,
                       angle_max_out=(screw.travel_max_m - screw.start_m) / per_rad)


@dataclass(frozen=True)
class DriveState:
    """A drive at one instant.  ``mode``: +1 / -1 turning, 0 stopped (stuck or at a stop);
    ``end_stop``: +1 / -1 resting against the upper / lower stop, else 0."""

    t_ps: int
    current_A: float
    motor_speed_rad_s: float
    motor_angle_rad: float
    output_angle_rad: float
    mode: int
    end_stop: int
    voltage_V: float


class DcDrive:
    """One motor + gearbox + load, advanced lazily to any global time (ps).

    Starts at rest at ``start_ps`` with zero current, motor angle 0 and no voltage.
    """

    def __init__(self, params: DriveParams, grid_step_ps: int, history_ps: int = 0,
                 start_ps: int = 0, encoder: QuadratureEncoder | None = None, name: str = ""):
        if type(grid_step_ps) is not int or grid_step_ps <= 0:
            raise PlantError(f"grid_step_ps must be a positive int, got {grid_step_ps!r}")
        self.params = p = params
        self.name = name
        self.encoder = encoder
        self.grid_step_ps = grid_step_ps
        self.history_ps = max(int(history_ps), 0)
        self._h = h = grid_step_ps * 1e-12
        R, L = p.resistance_ohm, p.inductance_H
        kt, ke = p.torque_constant_Nm_per_A, p.back_emf_constant_V_s_per_rad
        J, B = p.inertia_kg_m2, p.viscous_Nm_s_per_rad
        self._R, self._L, self._kt, self._ke, self._J, self._B = R, L, kt, ke, J, B
        self._den = kt * ke + R * B
        a11, a12, a21, a22 = -R / L, -ke / L, kt / J, -B / J
        self._a11, self._a12, self._a21, self._a22 = a11, a12, a21, a22
        det = a11 * a22 - a12 * a21
        self._alpha = alpha = (a11 + a22) / 2
        self._dhalf = (a11 - a22) / 2
        disc = self._dhalf ** 2 + a12 * a21  # = alpha^2 - det, without cancellation
        self._osc = disc < 0
        self._gamma = math.sqrt(disc) if disc >= 0 else 0.0
        self._beta = math.sqrt(-disc) if disc < 0 else 0.0
        if self._osc and self._beta * h > math.pi / 2:
            raise PlantError(
                f"drive {name!r}: the motor's electromechanical oscillation "
                f"({self._beta / (2 * math.pi):.0f} Hz) is too fast for solver.grid_step_ps = "
                f"{grid_step_ps} ps; use at most {int(math.pi / 2 / self._beta * 1e12)} ps")
        self._lam1 = alpha + self._gamma
        # theta(tau) = theta0 + wss tau + [A^-1 (e(tau) - e0)]_w
        self._k1, self._k2 = -a21 / det, a11 / det
        self._phi_h_entries = self._entries(self._phi(h))
        self._phi_table: dict[float, tuple[float, float, float, float]] = {}
        self._stick_h = math.exp(-R / L * h)
        self._tc = p.coulomb_Nm
        self._gp, self._gn = p.load_torque_pos_Nm, p.load_torque_neg_Nm
        self._i_up = (p.static_Nm + self._gp) / kt
        self._i_dn = (self._gn - p.static_Nm) / kt
        self._thmin, self._thmax = p.motor_angle_min_rad, p.motor_angle_max_rad
        self._inv_n = 1.0 / p.ratio
        self._hb = p.backlash_rad / 2
        self._linear = (p.coulomb_Nm == 0 and p.static_Nm == 0 and self._gp == self._gn
                        and self._thmin == -_INF and self._thmax == _INF and self._hb == 0)
        # committed state
        self._t = start_ps
        self._grid_next = (start_ps // grid_step_ps + 1) * grid_step_ps
        self._i = self._w = self._th = self._y = 0.0
        self._blk = -1 if self._thmin == 0.0 else (1 if self._thmax == 0.0 else 0)
        self._mode = 1 if self._linear else 0
        self._V = 0.0
        self._ss_table: dict[float, tuple[tuple, tuple]] = {}
        self._set_ss(0.0)
        self._t_seen = start_ps  # latest time a query was answered for
        self._version = 0
        self._qcache: tuple | None = None
        self._hist: deque = deque()
        self._record()
        self._listeners: list[Callable[[int, float], None]] = []

    # -- public API -----------------------------------------------------------------------

    @property
    def voltage_V(self) -> float:
        """The present input voltage."""
        return self._V

    @property
    def committed_ps(self) -> int:
        """Time of the latest committed state."""
        return self._t

    def set_voltage(self, t_ps: int, volts: float) -> None:
        """The input voltage is ``volts`` from ``t_ps`` on (until the next call)."""
        if type(t_ps) is not int:
            raise PlantError(f"drive {self.name!r}: time must be an int number of ps, "
                             f"got {t_ps!r}")
        volts = float(volts)
        if not math.isfinite(volts):
            raise PlantError(f"drive {self.name!r}: voltage {volts!r} at t={t_ps} ps")
        if t_ps < self._t_seen:
            raise PlantError(f"drive {self.name!r}: input at t={t_ps} ps arrives after the "
                             f"plant was already evaluated at t={self._t_seen} ps")
        if volts == self._V:
            return
        if self._grid_next <= t_ps:
            self.advance_to(t_ps)
        self._t_seen = t_ps  # (t_ps >= _t_seen was checked above)
        t0 = self._t
        if t_ps > t0:
            st = self._evolve(self._i, self._w, self._th, self._y, self._mode, self._blk,
                              self._V, (t_ps - t0) * 1e-12)
            self._i, self._w, self._th, self._y, self._mode, self._blk = st
            self._t = t_ps
        self._V = volts
        self._set_ss(volts)
        self._version += 1
        hist = self._hist  # self._record(), inline
        hist.append((self._t, self._i, self._w, self._th, self._y, self._mode, self._blk,
                     volts))
        oldest = self._t - self.history_ps
        while len(hist) > 1 and hist[1][0] <= oldest:
            hist.popleft()

    def advance_to(self, t_ps: int) -> None:
        """Commit every grid point up to ``t_ps`` (queries do this themselves)."""
        if t_ps > self._t_seen:
            self._t_seen = t_ps
        g = self._grid_next
        if g > t_ps:
            return
        step = self.grid_step_ps
        h = self._h
        t = self._t
        i = self._i  # (one by one: no tuple built and unpacked)
        w = self._w
        th = self._th
        y = self._y
        mode = self._mode
        blk = self._blk
        V = self._V
        p11, p12, p21, p22 = self._phi_h_entries
        k1, k2 = self._k1, self._k2
        kt, B = self._kt, self._B
        linear, hb, inv_n = self._linear, self._hb, self._inv_n
        listeners = self._listeners
        hist = self._hist
        while g <= t_ps:
            done = False
            if g - t == step:  # a full grid step
                if mode != 0:
                    if mode > 0:
                        iss, wss, c = self._ss_pos
                    else:
                        iss, wss, c = self._ss_neg
                    ei = i - iss
                    ew = w - wss
                    ni = p11 * ei + p12 * ew
                    nw = p21 * ei + p22 * ew
                    i1 = iss + ni
                    w1 = wss + nw
                    th1 = th + wss * h + k1 * (ni - ei) + k2 * (nw - ew)
                    # plain if the speed keeps its sign, the speed has no minimum inside
                    # and no end stop is reached: mode * w > 0 and mode * w1 > 0, and not
                    # (d0 < 0 < d1) for d = mode * (kt i - B w - c), as sign tests on
                    # floats (the same outcomes, fewer operations)
                    if linear:
                        done = True
                    elif mode > 0:
                        if w > 0.0 and w1 > 0.0:
                            x0 = kt * i - B * w - c
                            x1 = kt * i1 - B * w1 - c
                            done = not (x0 < 0.0 < x1) and th1 < self._thmax
                    elif w < 0.0 and w1 < 0.0:
                        x0 = kt * i - B * w - c
                        x1 = kt * i1 - B * w1 - c
                        done = not (x0 > 0.0 > x1) and th1 > self._thmin
                    if done:
                        i, w, th = i1, w1, th1
                        if hb:
                            u = th * inv_n
                            y = min(max(y, u - hb), u + hb)
                else:
                    iinf = V / self._R
                    i1 = iinf + (i - iinf) * self._stick_h
                    if (blk == 1 or i1 <= self._i_up) and (blk == -1 or i1 >= self._i_dn):
                        i = i1
                        done = True
            if not done:
                i, w, th, y, mode, blk = self._evolve(i, w, th, y, mode, blk, V,
                                                      (g - t) * 1e-12)
            t = g
            hist.append((g, i, w, th, y, mode, blk, V))
            if listeners:
                out = y if hb else th * inv_n
                for fn in listeners:
                    fn(g, out)
            g += step
        self._t = t
        self._grid_next = g
        self._i = i
        self._w = w
        self._th = th
        self._y = y
        self._mode = mode
        self._blk = blk
        self._version += 1
        oldest = t - self.history_ps  # self._prune(), inline
        while len(hist) > 1 and hist[1][0] <= oldest:
            hist.popleft()

    def state(self, t_ps: int) -> DriveState:
        i, w, th, y, mode, blk, V = self._at(t_ps)
        return DriveState(t_ps, i, w, th, y if self._hb else th * self._inv_n, mode, blk, V)

    def current_A(self, t_ps: int) -> float:
        return self._at(t_ps)[0]

    def motor_speed_rad_s(self, t_ps: int) -> float:
        return self._at(t_ps)[1]

    def motor_angle_rad(self, t_ps: int) -> float:
        return self._at(t_ps)[2]

    def motor_torque_Nm(self, t_ps: int) -> float:
        """Electromagnetic torque ``Kt i``."""
        return self._kt * self._at(t_ps)[0]

    def output_angle_rad(self, t_ps: int) -> float:
        """Gearbox output angle (after backlash), 0 at the start."""
        st = self._at(t_ps)
        return st[3] if self._hb else st[2] * self._inv_n

    def output_speed_rad_s(self, t_ps: int) -> float:
        """Gearbox output speed (0 while the motor turns inside the backlash gap)."""
        i, w, th, y, *_ = self._at(t_ps)
        if self._hb:
            u = th * self._inv_n
            if not ((w > 0 and y == u - self._hb) or (w < 0 and y == u + self._hb)):
                return 0.0
        return w * self._inv_n

    def end_stop(self, t_ps: int) -> int:
        """+1 / -1 while resting against the upper / lower end stop, else 0."""
        return self._at(t_ps)[5]

    def encoder_count(self, t_ps: int) -> int:
        """The encoder's (unbounded) count at ``t_ps``; the counter chip wraps it."""
        if self.encoder is None:
            raise PlantError(f"drive {self.name!r} has no encoder")
        return self.encoder.count(self._at(t_ps)[2])

    def add_grid_listener(self, fn: Callable[[int, float], None]) -> None:
        """Call ``fn(t_ps, output_angle_rad)`` at every committed grid point (in order)."""
        self._listeners.append(fn)

    # -- internals ------------------------------------------------------------------------

    def _record(self) -> None:
        self._hist.append((self._t, self._i, self._w, self._th, self._y, self._mode,
                           self._blk, self._V))
        self._prune()

    def _prune(self) -> None:
        hist = self._hist
        oldest = self._t - self.history_ps
        while len(hist) > 1 and hist[1][0] <= oldest:
            hist.popleft()

    def _set_ss(self, V: float) -> None:
        """Steady state (i, w) and constant torque for both directions at voltage V (kept
        per voltage: a bridge applies a few hundred distinct voltages at most; not 0.0, which
        as a key would not tell -0.0 from 0.0)."""
        pair = self._ss_table.get(V) if V else None
        if pair is None:
            R, kt, ke, B, den = self._R, self._kt, self._ke, self._B, self._den
            c_pos = self._tc + self._gp
            c_neg = -self._tc + self._gn
            pair = ((B * V + ke * c_pos) / den, (kt * V - R * c_pos) / den, c_pos), \
                ((B * V + ke * c_neg) / den, (kt * V - R * c_neg) / den, c_neg)
            if V:
                if len(self._ss_table) >= _SS_TABLE_SIZE:
                    self._ss_table.clear()
                self._ss_table[V] = pair
        self._ss_pos, self._ss_neg = pair

    def _phi(self, tau: float) -> tuple[float, float]:
        """(E c, E s) with Phi(tau) = E c I + E s (A - alpha I)."""
        if self._osc:
            e = math.exp(self._alpha * tau)
            x = self._beta * tau
            return e * math.cos(x), e * math.sin(x) / self._beta
        e1 = math.exp(self._lam1 * tau)
        g = self._gamma
        if g == 0.0:
            return e1, e1 * tau
        m = math.expm1(-2.0 * g * tau)
        return e1 * (2.0 + m) * 0.5, -e1 * m / (2.0 * g)

    def _entries(self, phi: tuple[float, float]) -> tuple[float, float, float, float]:
        ec, es = phi
        return (ec + es * self._dhalf, es * self._a12, es * self._a21, ec - es * self._dhalf)

    def _phi_entries(self, tau: float) -> tuple[float, float, float, float]:
        """``self._entries(self._phi(tau))``, kept in a per-drive table for the shortcut of
        :meth:`_evolve`: a servo loop's queries repeat a few step lengths, and a table hit
        gives the very floats a new evaluation would.  (The solver's root searches try step
        lengths that do not come back: :meth:`_free` computes without the table.)"""
        entries = self._entries(self._phi(tau))
        table = self._phi_table
        if len(table) >= _PHI_TABLE_SIZE:
            table.clear()
        table[tau] = entries
        return entries

    def _free(self, i0, w0, th0, ss, tau):
        """Closed-form state after ``tau`` s in a moving mode with steady state ``ss``."""
        iss, wss, _ = ss
        # self._entries(self._phi(tau)), inline (the same operations in the same order)
        if self._osc:
            e = math.exp(self._alpha * tau)
            x = self._beta * tau
            ec, es = e * math.cos(x), e * math.sin(x) / self._beta
        else:
            e1 = math.exp(self._lam1 * tau)
            g = self._gamma
            if g == 0.0:
                ec, es = e1, e1 * tau
            else:
                m = math.expm1(-2.0 * g * tau)
                ec, es = e1 * (2.0 + m) * 0.5, -e1 * m / (2.0 * g)
        dh = self._dhalf
        p11, p12, p21, p22 = ec + es * dh, es * self._a12, es * self._a21, ec - es * dh
        ei = i0 - iss
        ew = w0 - wss
        ni = p11 * ei + p12 * ew
        nw = p21 * ei + p22 * ew
        return (iss + ni, wss + nw,
                th0 + wss * tau + self._k1 * (ni - ei) + self._k2 * (nw - ew))

    def _evolve(self, i, w, th, y, mode, blk, V, tau):
        """Exact hybrid evolution over ``tau`` seconds from a state; commits nothing.

        The common case first: the shaft turns on through the whole interval at the present
        voltage (no zero speed, no speed minimum dipping to zero, no end stop), which is
        :meth:`_move`'s plain outcome, computed here with the same operations in the same
        order.  Anything else goes to :meth:`_evolve_general`, which computes it all again
        (a test replaces this method by that one and compares)."""
        # (the tests of _move's on the signs of mode * x, as sign tests of x: the same
        # outcomes, fewer operations)
        if ((w > 0.0 if mode > 0 else mode < 0 and w < 0.0) and V == self._V and tau > 0.0
                and not self._linear):
            if mode > 0:
                iss, wss, c = self._ss_pos
            else:
                iss, wss, c = self._ss_neg
            entries = self._phi_table.get(tau)
            p11, p12, p21, p22 = entries if entries is not None else self._phi_entries(tau)
            ei = i - iss
            ew = w - wss
            ni = p11 * ei + p12 * ew
            nw = p21 * ei + p22 * ew
            w1 = wss + nw
            if w1 > 0.0 if mode > 0 else w1 < 0.0:
                kt, B = self._kt, self._B
                x0 = kt * i - B * w - c
                i1 = iss + ni
                x1 = kt * i1 - B * w1 - c
                th1 = th + wss * tau + self._k1 * (ni - ei) + self._k2 * (nw - ew)
                if (not (x0 < 0.0 < x1) and th1 < self._thmax if mode > 0
                        else not (x0 > 0.0 > x1) and th1 > self._thmin):
                    if self._hb:
                        u = th1 * self._inv_n
                        y = min(max(y, u - self._hb), u + self._hb)
                    return i1, w1, th1, y, mode, blk
        return self._evolve_general(i, w, th, y, mode, blk, V, tau)

    def _evolve_general(self, i, w, th, y, mode, blk, V, tau):
        """Exact hybrid evolution over ``tau`` seconds from a state; commits nothing."""
        if tau <= 0.0:
            return i, w, th, y, mode, blk
        if self._linear:
            i, w, th = self._free(i, w, th, self._ss_for(V, 1), tau)
            return i, w, th, y, mode, blk
        rem = tau
        dep = False
        for _ in range(_MAX_SWITCHES):
            if mode == 0:
                tb, s = self._breakaway(i, V, blk, rem)
                iinf = V / self._R
                if s == 0:
                    i = iinf + (i - iinf) * math.exp(-self._R / self._L * rem)
                    return i, w, th, y, mode, blk
                i = iinf + (i - iinf) * math.exp(-self._R / self._L * tb)
                rem -= tb
                mode, blk, dep = s, 0, True
                continue
            used, i, w, th, event = self._move(i, w, th, mode, V, rem, dep)
            if self._hb:
                u = th * self._inv_n
                y = min(max(y, u - self._hb), u + self._hb)
            if event == 0:
                return i, w, th, y, mode, blk
            rem -= used
            w = 0.0
            if event == _LIMIT:
                mode, blk, dep = 0, mode, False
            else:
                mode, dep = self._decide(i, blk)
            if rem <= 0.0:
                return i, w, th, y, mode, blk
        raise PlantError(f"drive {self.name!r}: more than {_MAX_SWITCHES} friction/stop "
                         f"switches within {tau * 1e6:.3f} us (solver bug; please report "
                         f"with the inputs)")

    def _ss_for(self, V, s):
        if V == self._V:
            return self._ss_pos if s > 0 else self._ss_neg
        c = (self._tc + self._gp) if s > 0 else (-self._tc + self._gn)
        return ((self._B * V + self._ke * c) / self._den,
                (self._kt * V - self._R * c) / self._den, c)

    def _decide(self, i, blk):
        """At zero speed: which way (if any) the shaft moves on; returns (mode, departing)."""
        if blk != 1 and i > self._i_up:
            return 1, True
        if blk != -1 and i < self._i_dn:
            return -1, True
        return 0, False

    def _breakaway(self, i0, V, blk, rem):
        """Stuck shaft: (time, direction) of breakaway within ``rem`` s, else (rem, 0).
        The current relaxes monotonically towards V/R, so each threshold is crossed at most
        once, at a time given in closed form."""
        up_ok = blk != 1
        dn_ok = blk != -1
        up, dn = self._i_up, self._i_dn
        if up_ok and i0 > up:
            return 0.0, 1
        if dn_ok and i0 < dn:
            return 0.0, -1
        iinf = V / self._R
        if up_ok and iinf > up:
            tb = self._L / self._R * math.log((iinf - i0) / (iinf - up))
            return (tb, 1) if tb < rem else (rem, 0)
        if dn_ok and iinf < dn:
            tb = self._L / self._R * math.log((i0 - iinf) / (dn - iinf))
            return (tb, -1) if tb < rem else (rem, 0)
        return rem, 0

    def _move(self, i0, w0, th0, s, V, tau, dep):
        """Turning in direction ``s`` for up to ``tau`` s.  Returns (time used, i, w, theta,
        event) where event is 0 (ran the whole interval), _ZERO (speed reached 0) or _LIMIT
        (hit the end stop in direction s)."""
        kt, B = self._kt, self._B
        if V == self._V:  # self._ss_for(V, s), inline for the present voltage
            ss = self._ss_pos if s > 0 else self._ss_neg
        else:
            ss = self._ss_for(V, s)
        c = ss[2]
        d0 = s * (kt * i0 - B * w0 - c)
        if s * w0 <= 0.0 and not dep:
            if d0 > 0.0:
                dep = True
            else:
                return 0.0, i0, 0.0, th0, _ZERO
        i1, w1, th1 = self._free(i0, w0, th0, ss, tau)
        d1 = s * (kt * i1 - B * w1 - c)
        tz = None
        if s * w1 <= 0.0:
            if d0 > 0.0 > d1:  # a maximum inside: the zero is after it
                tz = self._root_w(i0, w0, th0, ss, s, self._t_extremum(i0, w0, ss, V, tau),
                                  tau)
            elif d0 < 0.0 < d1 or d1 <= 0.0:  # a minimum inside, or decreasing all along
                if not dep:
                    hi = self._t_extremum(i0, w0, ss, V, tau) if d0 < 0.0 < d1 else tau
                    tz = self._root_w(i0, w0, th0, ss, s, 0.0, hi)
            if tz is None:  # rounding right after a breakaway: hold the speed at 0
                w1 = 0.0
        elif d0 < 0.0 < d1 and not dep:  # a minimum inside: does it dip to zero?
            te = self._t_extremum(i0, w0, ss, V, tau)
            if s * self._free(i0, w0, th0, ss, te)[1] <= 0.0:
                tz = self._root_w(i0, w0, th0, ss, s, 0.0, te)
        event = 0
        used = tau
        if tz is not None:
            used = tz
            i1, w1, th1 = self._free(i0, w0, th0, ss, tz)
            w1 = 0.0
            event = _ZERO
        lim = self._thmax if s > 0 else self._thmin
        if s * (th1 - lim) >= 0.0:
            tc = self._root_th(i0, w0, th0, ss, s, lim, used)
            i1 = self._free(i0, w0, th0, ss, tc)[0]
            return tc, i1, 0.0, lim, _LIMIT
        return used, i1, w1, th1, event

    def _t_extremum(self, i0, w0, ss, V, tau):
        """Time in [0, tau] where w' = 0, given that w' changes sign on [0, tau]."""
        kt, B, J = self._kt, self._B, self._J
        p = (kt * i0 - B * w0 - ss[2]) / J  # w'(0)
        di = (V - self._R * i0 - self._ke * w0) / self._L
        q = (kt * di - B * p) / J - self._alpha * p  # w''(0) - alpha w'(0)
        t = -1.0
        if q != 0.0:
            if self._osc:
                t = (math.atan2(-p, q / self._beta) % math.pi) / self._beta
            elif self._gamma == 0.0:
                t = -p / q
            else:
                x = -self._gamma * p / q
                if -1.0 < x < 1.0:
                    t = math.atanh(x) / self._gamma
        if not 0.0 <= t <= tau:  # rounding at the edges: bisect w' instead
            lo, hi = 0.0, tau
            sp = p > 0
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                i, w, _ = self._free(i0, w0, 0.0, ss, mid)
                if ((kt * i - B * w - ss[2]) > 0) == sp:
                    lo = mid
                else:
                    hi = mid
            t = 0.5 * (lo + hi)
        return t

    def _root_w(self, i0, w0, th0, ss, s, a, b):
        """First time in [a, b] where s*w <= 0, s*w being monotone there (s*w(b) <= 0)."""
        def f(t):
            return s * self._free(i0, w0, th0, ss, t)[1]
        return _bracket_root(f, a, b)

    def _root_th(self, i0, w0, th0, ss, s, lim, b):
        def f(t):
            return s * (lim - self._free(i0, w0, th0, ss, t)[2])
        return _bracket_root(f, 0.0, b)

    def _at(self, t_ps: int):
        """(i, w, theta, y, mode, blk, V) at ``t_ps``, from the last commit at or before it."""
        qc = self._qcache
        if qc is not None and qc[0] == t_ps and qc[1] == self._version:
            return qc[2]
        if t_ps >= self._t:
            # at or after the latest commit: from the committed state, no history lookup
            if t_ps > self._t_seen:  # self.advance_to(t_ps), its early return inline
                self._t_seen = t_ps
            if self._grid_next <= t_ps:
                self.advance_to(t_ps)
            t0 = self._t
            V = self._V
            if t_ps > t0:
                i, w, th, y, mode, blk = self._evolve(self._i, self._w, self._th, self._y,
                                                      self._mode, self._blk, V,
                                                      (t_ps - t0) * 1e-12)
                res = (i, w, th, y, mode, blk, V)
            else:
                res = (self._i, self._w, self._th, self._y, self._mode, self._blk, V)
            self._qcache = (t_ps, self._version, res)
            return res
        base = None
        for rec in reversed(self._hist):
            if rec[0] <= t_ps:
                base = rec
                break
        if base is None:
            raise PlantError(f"drive {self.name!r}: t={t_ps} ps is older than the kept "
                             f"history (from t={self._hist[0][0]} ps; raise "
                             f"solver.history_ps)")
        t0, i, w, th, y, mode, blk, V = base
        if t_ps > t0:
            i, w, th, y, mode, blk = self._evolve(i, w, th, y, mode, blk, V,
                                                  (t_ps - t0) * 1e-12)
        res = (i, w, th, y, mode, blk, V)
        self._qcache = (t_ps, self._version, res)
        return res


def _bracket_root(f, a: float, b: float) -> float:
    """A time t in [a, b] with f(t) <= 0 and f just before t > 0, for f decreasing through 0
    (f(b) <= 0).  Illinois false position with bisection fallback, to ~1e-15 s."""
    fa = f(a)
    if fa <= 0.0:
        return a
    fb = f(b)
    side = 0
    for _ in range(200):
        if b - a <= 1e-15 + 1e-13 * b:
            break
        t = b - fb * (b - a) / (fb - fa) if fb != fa else 0.5 * (a + b)
        if not a < t < b:
            t = 0.5 * (a + b)
        ft = f(t)
        if ft > 0.0:
            a, fa = t, ft
            if side == -1:
                fb *= 0.5
            side = -1
        else:
            b, fb = t, ft
            if side == 1:
                fa *= 0.5
            side = 1
        if ft == 0.0:
            break
    return b


class WheelDrive(DcDrive):
    """A wheel motor of the mobile base."""

    def __init__(self, cfg: PlantConfig, start_ps: int = 0, name: str = "wheel"):
        self.wheel_radius_m = cfg.wheel.radius_m
        super().__init__(wheel_drive_params(cfg.motor, cfg.wheel_gearbox, cfg.wheel,
                                            cfg.world.gravity_m_s2),
                         cfg.solver.grid_step_ps, cfg.solver.history_ps, start_ps,
                         QuadratureEncoder.from_config(cfg.encoder), name)

    def wheel_angle_rad(self, t_ps: int) -> float:
        return self.output_angle_rad(t_ps)

    def travel_m(self, t_ps: int) -> float:
        """Distance rolled on the floor since the start (signed)."""
        return self.output_angle_rad(t_ps) * self.wheel_radius_m


class ScrewDrive(DcDrive):
    """The z axis: motor, gearbox, lead screw, end stops."""

    def __init__(self, cfg: PlantConfig, start_ps: int = 0, name: str = "z"):
        self.start_m = cfg.screw.start_m
        self.lead_m_per_rev = cfg.screw.lead_m_per_rev
        super().__init__(screw_drive_params(cfg.motor, cfg.z_gearbox, cfg.screw,
                                            cfg.world.gravity_m_s2),
                         cfg.solver.grid_step_ps, cfg.solver.history_ps, start_ps,
                         QuadratureEncoder.from_config(cfg.encoder), name)

    def position_m(self, t_ps: int) -> float:
        """Height of the z stage (m)."""
        return self.start_m + self.output_angle_rad(t_ps) * self.lead_m_per_rev / (2 * math.pi)
