#!/usr/bin/python3
"""Golden data for tests/test_controller_tick_golden.cpp: the default digital controller's tick.

Written from the equations (docs/ARCHITECTURE.md, docs/MODEL.md, the paper's eqs. 13-17 and 31),
not from the C++: the predictor is a state-space matrix product, the reference filter a Tustin
step solved as a linear system each tick with its input stage in the form
(tau + T) r_s = tau r_s' + T r, the law in SI units (m/s, m/s^2) rather than per tick, the
dither a closed-form triangle of the tick index. Parameters from tests/data/controller_params.txt
(the C++ default design, dumped by the test's "[.generate]" case). Run from the repository root:
  /usr/bin/python3 tests/golden/controller_tick.py
which writes tests/data/controller_tick.txt (the inputs and the expected outputs, 17 digits).
"""
import math
import os

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(HERE, "..", "data")
TICKS = 400


def read_params(path):
    p = {}
    with open(path) as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            key, value = line.split()
            p[key] = float(value)
    return p


def sat(u):
    """The smooth saturation of K_dp and the friction sign: u(27 + u^2)/(27 + 9u^2), +-1 beyond 3."""
    if abs(u) >= 3.0:
        return math.copysign(1.0, u)
    return u * (27.0 + u * u) / (27.0 + 9.0 * u * u)


def finite(v):
    return math.isfinite(v)


class Controller:
    def __init__(self, p):
        # The default composition (DigitalController): the dither for the dead band.
        self.p = p
        self.T = p["tick_s"]  # the controller's one tick
        # Predictor, eqs. 13-17 (order 4): s = [x, v, d, q], e = y - x;
        # s+ = A s + L y, outputs (x, v, a) = C s + D y.
        beta, la, ld, ma, md = (p["predictor." + k] for k in ("beta", "l_a", "l_d", "m_a", "m_d"))
        self.A = np.array([[1.0, 1.0, 0.0, 0.0],
                           [-la, 1.0, 1.0, ma],
                           [-ld, 0.0, 1.0, md],
                           [-1.0, 0.0, 0.0, 1.0 - beta]])
        self.L = np.array([0.0, la, ld, 1.0])
        self.C = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [-la, 0.0, 1.0, ma]])
        self.D = np.array([0.0, 0.0, la])
        self.s = None  # started by the first reading
        # Reference filter: slew limit, acceleration limit, first-order stage,
        # omega^2/(s^2 + 2 zeta omega s + omega^2).
        w = 2.0 * math.pi * p["reference.natural_frequency_hz"]
        z = p["reference.damping_ratio"]
        self.w2, self.zw = w * w, 2.0 * z * w
        h = 0.5 * self.T
        Af = np.array([[0.0, 1.0], [-self.w2, -self.zw]])
        self.tustin_lhs = np.eye(2) - h * Af
        self.tustin_rhs = np.eye(2) + h * Af
        self.tustin_b = h * np.array([0.0, self.w2])
        rate = p["reference.max_rate_m_per_s"]
        self.max_step = rate * self.T if rate > 0 else math.inf
        self.tau_in = p["reference.input_time_constant_s"]
        self.max_step_change = p["reference.max_acceleration_m_per_s2"] * self.T * self.T
        # The jerk output's lead t_j (j + t_j (j - j_prev)/T, its share bounded; 0: none).
        self.jerk_lead = p["reference.jerk_lead_s"]
        bound = p["reference.max_jerk_lead_m_per_s3"]
        self.max_jerk_lead = bound if bound > 0 else math.inf
        self.jerk = 0.0
        self.shaped_step = 0.0  # the shaped input's last step, m/tick
        self.last_input = 0.0
        self.slewed = 0.0
        self.smoothed = 0.0
        self.filter = np.zeros(2)  # r_x, r_x'
        self.acceleration = 0.0
        self.last_reference = 0.0
        # Law state.
        self.integral = 0.0  # x_i, m*tick
        self.tick = 0

    def shape(self, r):
        # Rate limit V, acceleration limit A per tick: land on r when r is within reach of both;
        # else accelerate towards it, or brake at A once the distance beyond r's own step is
        # within the braking distance w^2/(2A) + 1.5 w of the closing step w.
        V, A = self.max_step, self.max_step_change
        if A <= 0:
            return self.slewed + min(max(r - self.slewed, -V), V)
        distance = r - self.slewed
        own = min(max(r - self.last_input, -V), V)
        self.last_input = r
        want = min(max(distance, -V), V)
        if abs(want - self.shaped_step) > A or want != distance:
            ahead = distance - own
            direction = 1.0 if ahead > 0 else -1.0
            closing = direction * (self.shaped_step - own)
            if closing > 0 and closing * closing / (2.0 * A) + 1.5 * closing >= abs(ahead):
                want = self.shaped_step - direction * A
        self.shaped_step += min(max(want - self.shaped_step, -A), A)
        return self.slewed + self.shaped_step

    def reference_filter(self, r):
        self.slewed = self.shape(r)
        previous = self.smoothed
        # Backward Euler of tau r_s' = r - r_s: (tau + T) r_s = tau r_s(previous) + T r.
        self.smoothed = (self.tau_in * previous + self.T * self.slewed) / (self.tau_in + self.T)
        rhs = self.tustin_rhs @ self.filter + self.tustin_b * (previous + self.smoothed)
        self.filter = np.linalg.solve(self.tustin_lhs, rhs)
        rx, rdot = self.filter
        rddot = self.w2 * (self.smoothed - rx) - self.zw * rdot
        jerk = (rddot - self.acceleration) / self.T
        self.acceleration = rddot
        lead = min(max(self.jerk_lead * (jerk - self.jerk) / self.T, -self.max_jerk_lead),
                   self.max_jerk_lead)
        self.jerk = jerk
        return rx, rdot, rddot, jerk + lead

    def dither(self):
        n = int(self.p["law.dead_band.dither.period_ticks"])
        a = self.p["law.dead_band.dither.amplitude_a"]
        quarter = n // 4
        level = quarter - abs((self.tick + quarter) % n - 2 * quarter)  # 0 at k = 0, rising
        return a * (4.0 * level / n)

    def kdp(self, e_v):
        """K_dp of eq. 31 on the error in volts: outer e + (inner - outer) knee sat(e/knee)."""
        inner = self.p["law.proportional.inner_slope"]
        outer = self.p["law.proportional.outer_slope"]
        knee = self.p["law.proportional.knee_v"]
        return outer * e_v + (inner - outer) * knee * sat(e_v / knee)

    def friction(self, rdot, rddot):
        p = self.p
        led = rdot + p["law.friction.lead_s"] * rddot  # m/s
        ic = p["law.friction.current_a"]
        hump = max(p["law.friction.breakaway_current_a"] - ic, 0.0)
        u = led / p["law.friction.stribeck_velocity_m_per_s"]
        t = 1.0 - u * u / 8.0  # (1 - u^2/8)^8 in place of exp(-u^2), 0 beyond
        curve = ic + hump * t ** 8 if t > 0 else ic
        return sat(led / p["law.friction.velocity_scale_m_per_s"]) * curve

    def flow_force(self, rx):
        p = self.p
        lap = p["law.flow_force.lap_m"]
        opening = min(max(abs(rx) - lap, 0.0), p["law.flow_force.max_opening_m"] - lap)
        return p["law.flow_force.current_per_position_a_per_m"] * math.copysign(opening, rx)

    def step(self, reference_m, measurement_v):
        p, T = self.p, self.T
        if not finite(reference_m):
            reference_m = self.last_reference  # hold the last finite reference
        self.last_reference = reference_m
        rx, rdot, rddot, jerk = self.reference_filter(reference_m)

        y = (measurement_v - p["input.sensor_bias_v"]) / p["input.sensor_gain_v_per_m"]
        if self.s is None:
            self.s = np.array([y if finite(y) else 0.0, 0.0, 0.0, 0.0])
        if not finite(y):
            y = self.s[0]  # coast: the reading replaced by the prediction x(i+1)
        model_error = y - self.s[0]
        xhat, vhat, ahat = self.C @ self.s + self.D * y
        self.s = self.A @ self.s + self.L * y

        b = p["law.length_to_current_a_per_m"]
        ks = p["input.sensor_gain_v_per_m"]
        d = p["law.error_delay_s"]
        delayed = rx - d * rdot + 0.5 * d * d * rddot  # r_d, the reference as the loop delays it
        e = delayed - xhat
        u = (p["law.bias_current_a"]
             + b * (p["law.feedforward"] * rx
                    + p["law.reference_rate"] * rdot * T
                    + p["law.reference_acceleration"] * rddot * T ** 2
                    + p["law.reference_jerk"] * jerk * T ** 3
                    + p["law.integral"] * self.integral
                    + self.kdp(ks * e) / ks
                    - p["law.rate"] * vhat
                    - p["law.acceleration"] * ahat)
             + self.friction(rdot, rddot) + self.flow_force(rx))
        dither = self.dither()
        demand = u + dither
        i_max = p["law.max_current_a"]
        current = min(max(demand, 0.0), i_max) if not math.isnan(demand) else 0.0
        # Conditional integration: frozen while clamped with the error pushing further out.
        frozen = (demand > i_max and e > 0) or (demand < 0 and e < 0)
        if not frozen and finite(e):
            self.integral += e
        self.tick += 1
        return dict(current=current, xnext=self.s[0], vnext=self.s[1], model_error=model_error,
                    rx=rx, integral=self.integral, dither=dither)


def inputs(p):
    """Reference and sensor voltage per tick: rest, a step, a ramp, steps far enough to saturate
    the current both ways, readings that are NaN or infinite, references that are NaN or inf.
    The spool position is a lagged copy of the reference with a ripple (not a closed loop)."""
    r = np.zeros(TICKS)
    x = np.zeros(TICKS)
    tau = np.zeros(TICKS)
    for k in range(TICKS):
        if k < 40:
            r[k], tau[k] = 0.0, 0.5e-3
        elif k < 140:
            r[k], tau[k] = 0.2e-3, 0.5e-3
        elif k < 240:
            r[k], tau[k] = 0.2e-3 - 0.5e-3 * (k - 140) / 100.0, 0.5e-3
        elif k < 300:
            r[k], tau[k] = 1.0e-3, 0.5e-3
        elif k < 360:
            r[k], tau[k] = -1.0e-3, 20e-3  # the spool lags far behind
        else:
            r[k], tau[k] = 0.1e-3, 0.5e-3
    T = p["tick_s"]
    for k in range(1, TICKS):
        g = T / (tau[k] + T)
        x[k] = x[k - 1] + g * (r[k - 1] - x[k - 1])
    ticks = np.arange(TICKS)
    x += 2e-6 * np.sin(2.0 * np.pi * ticks / 7.0)  # a ripple the predictor sees
    # A reading that swings 0.3 mm at 1.1 kHz over ticks 250-289: v and a estimates large enough
    # that I_ref sits at 0 and at I_max in turn (the clamp, the integral frozen).
    swing = (ticks >= 250) & (ticks < 290)
    x[swing] += 0.3e-3 * np.sin(2.0 * np.pi * ticks[swing] / 9.0)
    v = p["input.sensor_bias_v"] + p["input.sensor_gain_v_per_m"] * x
    v[120] = v[121] = math.nan
    v[122] = math.inf
    v[200] = -math.inf
    r[180] = math.nan
    r[181] = math.inf
    return r, v


def main():
    p = read_params(os.path.join(DATA, "controller_params.txt"))
    r, v = inputs(p)
    c = Controller(p)
    fmt = lambda x: f"{x:.17g}"
    with open(os.path.join(DATA, "controller_tick.txt"), "w") as out:
        out.write("# tests/golden/controller_tick.py from tests/data/controller_params.txt: per tick\n"
                  "# k reference_m measurement_v i_ref_a x_next_m v_next_m_per_tick model_error_m"
                  " r_x_m integral_m dither_a\n")
        for k in range(TICKS):
            o = c.step(r[k], v[k])
            row = [r[k], v[k], o["current"], o["xnext"], o["vnext"], o["model_error"], o["rx"],
                   o["integral"], o["dither"]]
            out.write(f"{k} " + " ".join(fmt(x) for x in row) + "\n")


if __name__ == "__main__":
    main()
