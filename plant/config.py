"""Validated plant parameters: :class:`PlantConfig` (the plant FMU's parameters, docs/fmi.md §2.1).

The dataclass checks each field's type and range on construction (one-line :class:`PlantError`
naming the field and the allowed range) and :meth:`PlantConfig.resolved` fills the defaults,
the hardware profile's values and the per-joint and per-body lengths of a model.
"""

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ._vendor.arm import DEFAULT_Q0
from .errors import PlantError
from .hardware import PROFILE_NAMES, profile_fields

__all__ = ["PlantConfig"]

_JOINT_FIELDS = (
    "free_swinging",
    "failure_time",
    "passive_damping",
    "dist_amplitude",
    "dist_frequency",
    "dist_phase",
    "dist_bias",
    "q0",
    "qd0",
)
_BODY_FIELDS = ("link_mass_scale", "link_inertia_scale")
_MEAS_FIELDS = ("encoder_resolution", "encoder_noise", "rate_resolution", "rate_noise")
#: sensing fields a hardware profile sets (``None`` = not set: the profile's value, else the default)
_SENSE_DEFAULTS = {
    "encoder_resolution": 0.0,
    "encoder_noise": 0.0,
    "rate_resolution": 0.0,
    "rate_noise": 0.0,
    "resolver_bits": 0,
    "rate_filter_hz": math.inf,
    "base_att_noise": 0.0,
    "gyro_noise": 0.0,
    "gyro_bias": (0.0, 0.0, 0.0),
    "latency_steps": 0,
}
#: measured outputs a dropout may name (1-based index, as the FMU's variables): name -> size or None (per joint)
_DROPOUT_OUTPUTS = {"q": None, "qd": None, "base_quat": 4, "base_omega": 3}
_LATENCY_MAX = 100000

# drive: per-joint fields (default zeros, gear_ratio ones) and their units
_DRIVE_JOINT_FIELDS = {
    "armature": "kg.m^2",
    "gear_ratio": "",
    "friction_coulomb": "N.m",
    "friction_static": "N.m",
    "friction_viscous": "N.m.s/rad",
}
#: scalar drive fields a hardware profile sets (``None`` = not set: the profile's value, else the default)
_DRIVE_DEFAULTS = {"torque_bandwidth_hz": math.inf, "ripple_fraction": 0.0}
_SEED_MAX = (1 << 32) - 1


def _dropout_parse(ch, n):
    """Row index of a dropout channel name (``"qd[3]"``, 1-based) in a sensing sample (see
    :mod:`plant.kernel`); with ``n`` None only the form is checked."""
    allowed = "'q[i]', 'qd[i]' (i = 1..n), 'base_quat[1..4]' or 'base_omega[1..3]'"
    name, _, rest = ch.partition("[")
    idx = rest[:-1] if rest.endswith("]") else ""
    if name not in _DROPOUT_OUTPUTS or not idx.isdigit():
        raise PlantError(f"dropout_channel: must be '' or one of {allowed}, got {ch!r}")
    i = int(idx)
    size = _DROPOUT_OUTPUTS[name]
    if size is None and n is None:
        if i < 1:
            raise PlantError(f"dropout_channel: index of {name} must be >= 1 (1-based), got {ch!r}")
        return 0
    top = n if size is None else size
    if not 1 <= i <= top:
        raise PlantError(f"dropout_channel: index of {name} must be in 1..{top}, got {ch!r}")
    if n is None:
        return 0
    return {"q": 0, "qd": n, "base_quat": 2 * n, "base_omega": 2 * n + 4}[name] + i - 1


def _as_tuple(name, value, kind):
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
        raise PlantError(f"{name}: must be a sequence of {kind} values, got {value!r}")
    out = []
    for x in value.tolist() if isinstance(value, np.ndarray) else value:
        if kind == "bool":
            if isinstance(x, (bool, np.bool_)) or (isinstance(x, (int, np.integer)) and x in (0, 1)):
                out.append(bool(x))
                continue
            raise PlantError(f"{name}: must contain booleans, got {x!r}")
        if isinstance(x, (bool, np.bool_)) or not isinstance(x, (int, float, np.integer, np.floating)):
            raise PlantError(f"{name}: must contain finite numbers, got {x!r}")
        if not math.isfinite(float(x)):
            raise PlantError(f"{name}: must contain finite numbers, got {x!r}")
        out.append(float(x))
    return tuple(out)


@dataclass(frozen=True)
class PlantConfig:
    """Validated plant parameters (the plant FMU's parameters, docs/fmi.md §2.1).

    Per-joint fields take one value per arm joint (n of them); ``None`` selects the default
    (``False``/zeros; ``q0``: :data:`DEFAULT_Q0`, the default arm's home, for a model of its joint count,
    else zeros). Body fields take
    one value per body including the base (8 for ssrms7); ``None`` = ones. Lengths are checked
    against the model when the plant is built.

    Attributes
    ----------
    model_file : str or None
        MJCF path; ``None``/``""`` = bundled ``plant/models/ssrms7.xml``.
    free_swinging : tuple of bool, (n,)
        Joint i fails free-swinging at ``failure_time[i]``.
    failure_time : tuple of float, (n,)
        s, >= 0.
    passive_damping : tuple of float, (n,)
        N·m·s/rad, >= 0, viscous friction left in a failed joint.
    link_mass_scale, link_inertia_scale : tuple of float, (nbody,)
        Truth/nominal factors, > 0.
    dist_amplitude, dist_frequency, dist_phase, dist_bias : tuple of float, (n,)
        N·m, Hz (>= 0), rad, N·m.
    q0, qd0 : tuple of float, (n,)
        rad, rad/s.
    step_size : float
        Internal RK4 step, s, > 0 and <= 1.
    encoder_resolution : float
        Quantisation step of the measured joint angles (output ``q``), rad, >= 0; 0 = none.
        Measured ``q`` is the nearest multiple of it (ties to even). A reference value:
        1.745e-4 rad (0.01 deg), the absolute joint position sensor of DLR's lightweight-robot
        joint (DLR Institute of Robotics and Mechatronics, "Lightweight Robot" joint sensors page,
        dlr.de/rm, tabid-3978), the joint technology DLR's ROKVISS arm flight-tested on the ISS
        in 2005-2010. The SSRMS joint itself senses position with resolvers (Joint drive
        development for the Space Station Remote Manipulator System, 1990, ADS 1990ecev.confW....B);
        no public figure of its resolution was found.
    encoder_noise : float
        Standard deviation of the white Gaussian noise added to the measured joint angles before
        quantisation, rad, >= 0; 0 = none.
    rate_resolution : float
        Quantisation step of the measured joint rates (output ``qd``), rad/s, >= 0; 0 = none.
    rate_noise : float
        Standard deviation of the noise on the measured joint rates, rad/s, >= 0; 0 = none.
    resolver_bits : int
        0 (default) = exact rates; 1..32: the measured rate of joint i is the motor-side angle
        N_i q_i counted in quanta of 2 pi / 2**bits (c = floor(N_i q_i / quantum)), differenced over
        one internal step and divided by N_i: ``(c_k - c_(k-1)) quantum / N_i / step_size`` (the
        exact rate before the first step).
    rate_filter_hz : float
        Corner of the first-order hardware filter on the measured rates, Hz, > 0; ``inf``
        (default) = none. Exact discretisation per internal step: ``y += a (x - y)``,
        ``a = 1 - exp(-2 pi f step_size)``; it starts at the first sample. ``rate_noise`` enters
        before the filter, ``rate_resolution`` after it.
    base_att_noise : float
        Star-tracker noise on the measured ``base_quat``, rad (1 sigma per axis of a rotation
        vector in the base frame), >= 0; default 0.
    gyro_noise : float
        White noise on the measured ``base_omega``, rad/s per sample, >= 0; default 0.
    gyro_bias : tuple of float, (3,)
        Constant bias on the measured ``base_omega``, rad/s (base frame); default zeros.
    latency_steps : int
        Every measured output (``q``, ``qd``, ``base_quat``, ``base_omega``, ``meas_valid``) is the
        sample of that many internal steps earlier (before then: the first sample), >= 0;
        default 0.
    dropout_channel : str
        ``""`` (default) = none, else one measured output channel, 1-based as the FMU's variables:
        ``"q[3]"``, ``"qd[5]"``, ``"base_quat[1]"``, ``"base_omega[2]"``. Its samples taken at
        internal steps t_k in [``dropout_start``, ``dropout_end``) s hold the last valid sample and
        mark the joint's ``meas_valid`` false (a base channel has no flag); with a latency the
        outputs show it that many steps later.
    dropout_start, dropout_end : float
        s, >= 0, end >= start.
    detection_latency : float
        s, >= 0: output ``failed[i]`` turns true at the first internal step at least this long
        after joint i's failure step.
    hardware_profile : str
        ``"ideal"`` (default), ``"optimistic"``, ``"nominal"`` or ``"pessimistic"``
        (:mod:`plant.hardware`): fills every sensing (and drive) field left at ``None``;
        a value set explicitly wins over the profile, the profile over the default.
    noise_seed : int
        Seed of the measurement noise, 0 <= seed < 2**32. The noise of joint i at a sample is a
        function of (seed, internal step counter, channel) only: the same seed gives the same
        outputs, a restored state (``set_state``) the same noise, whatever the step split.
    armature : tuple of float, (n,)
        MuJoCo ``dof_armature`` of each arm joint, kg·m², >= 0 (the reflected rotor inertia
        J_m N²); all zeros (default) keeps the model file's own. A joint that fails (free-swinging,
        damped or not) is decoupled from its gear: its armature is 0 from the failure on.
    gear_ratio : tuple of float, (n,)
        Motor turns per joint turn N, > 0 (default 1): scales the ripple's period, and the
        motor-side resolver sees N q.
    torque_bandwidth_hz : float
        Bandwidth f_t of the first-order torque (current) loop, Hz, > 0; ``inf`` = off; ``None``
        (default) = the hardware profile's value, else ``inf``:
        the applied motor torque follows the command, ``y' = 2 π f_t (τ_cmd − y)``, from y = 0 at
        reset, solved exactly per internal step.
    friction_coulomb, friction_static, friction_viscous : tuple of float, (n,)
        Friction of an ACTIVE joint (a failed joint has none; ``None`` = the hardware profile's
        value, else zeros): Coulomb F_c (N·m, >= 0), static F_s
        (N·m, 0 = equal to F_c, else >= F_c) and viscous b (N·m·s/rad, >= 0); stick-slip
        included (a joint at rest stays at rest while the rest of its torque is below F_s).
        Integrated implicitly (:func:`plant.kernel.dissipate`). Part of ``tau_dist``.
    ripple_fraction : float
        Torque ripple amplitude as a fraction of the delivered motor torque |u|, >= 0 (0 = off;
        ``None`` (default) = the hardware profile's value, else 0):
        ``ripple_fraction |u| sin(ripple_periods_per_rev N q_i)``. Part of ``tau_dist``.
    ripple_periods_per_rev : float
        Ripple periods per motor revolution, > 0 (default 48).
    """

    model_file: str = None
    free_swinging: tuple = None
    failure_time: tuple = None
    passive_damping: tuple = None
    link_mass_scale: tuple = None
    link_inertia_scale: tuple = None
    dist_amplitude: tuple = None
    dist_frequency: tuple = None
    dist_phase: tuple = None
    dist_bias: tuple = None
    q0: tuple = None
    qd0: tuple = None
    step_size: float = 1e-3
    encoder_resolution: float = None
    encoder_noise: float = None
    rate_resolution: float = None
    rate_noise: float = None
    # sensing (the resolver's gear ratio is the drive's gear_ratio)
    resolver_bits: int = None
    rate_filter_hz: float = None
    base_att_noise: float = None
    gyro_noise: float = None
    gyro_bias: tuple = None
    latency_steps: int = None
    dropout_channel: str = ""
    dropout_start: float = 0.0
    dropout_end: float = 0.0
    detection_latency: float = 0.0
    hardware_profile: str = "ideal"
    noise_seed: int = 0
    # drive
    armature: tuple = None
    gear_ratio: tuple = None
    torque_bandwidth_hz: float = None
    friction_coulomb: tuple = None
    friction_static: tuple = None
    friction_viscous: tuple = None
    ripple_fraction: float = None
    ripple_periods_per_rev: float = 48.0

    def __post_init__(self):
        mf = self.model_file
        if mf is not None and not isinstance(mf, str):
            if hasattr(mf, "__fspath__"):
                object.__setattr__(self, "model_file", str(mf))
            else:
                raise PlantError(f"model_file: must be a path string or None, got {type(mf).__name__}")
        for name in _JOINT_FIELDS + _BODY_FIELDS:
            v = getattr(self, name)
            if v is not None:
                object.__setattr__(self, name, _as_tuple(name, v, "bool" if name == "free_swinging" else "float"))
        s = self.step_size
        if (
            isinstance(s, bool)
            or not isinstance(s, (int, float, np.integer, np.floating))
            or not math.isfinite(float(s))
            or not 0.0 < float(s) <= 1.0
        ):
            raise PlantError(f"step_size: must be a finite number in (0, 1] s, got {s!r}")
        object.__setattr__(self, "step_size", float(s))
        for name in ("failure_time", "passive_damping", "dist_frequency"):
            v = getattr(self, name)
            if v is not None and any(x < 0.0 for x in v):
                raise PlantError(f"{name}: must be >= 0, got {v}")
        for name in _BODY_FIELDS:
            v = getattr(self, name)
            if v is not None and any(x <= 0.0 for x in v):
                raise PlantError(f"{name}: must be > 0 (a physical mass/inertia), got {v}")
        for name in _MEAS_FIELDS:
            v = getattr(self, name)
            if v is None:
                continue
            if (
                isinstance(v, bool)
                or not isinstance(v, (int, float, np.integer, np.floating))
                or not math.isfinite(float(v))
                or float(v) < 0.0
            ):
                unit = "rad/s" if name.startswith("rate") else "rad"
                raise PlantError(f"{name}: must be a finite number >= 0 {unit} (0 = off), got {v!r}")
            object.__setattr__(self, name, float(v))
        seed = self.noise_seed
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed <= _SEED_MAX:
            raise PlantError(f"noise_seed: must be an integer in [0, {_SEED_MAX}], got {seed!r}")
        object.__setattr__(self, "noise_seed", int(seed))
        self._check_sensing()
        self._check_drive()

    def _check_sensing(self):
        """Range checks of the sensing fields (one-line :class:`PlantError` naming field and range)."""
        b = self.resolver_bits
        if b is not None:
            if isinstance(b, bool) or not isinstance(b, (int, np.integer)) or not 0 <= b <= 32:
                raise PlantError(f"resolver_bits: must be an integer in 1..32 (0 = exact rates), got {b!r}")
            object.__setattr__(self, "resolver_bits", int(b))
        f = self.rate_filter_hz
        if f is not None:
            if isinstance(f, bool) or not isinstance(f, (int, float, np.integer, np.floating)) or not float(f) > 0.0:
                raise PlantError(f"rate_filter_hz: must be a number > 0 Hz (inf = no filter), got {f!r}")
            object.__setattr__(self, "rate_filter_hz", float(f))
        for name in ("base_att_noise", "gyro_noise", "dropout_start", "dropout_end", "detection_latency"):
            v = getattr(self, name)
            if v is None:
                continue
            if (
                isinstance(v, bool)
                or not isinstance(v, (int, float, np.integer, np.floating))
                or not math.isfinite(float(v))
                or float(v) < 0.0
            ):
                unit = {"base_att_noise": "rad", "gyro_noise": "rad/s"}.get(name, "s")
                raise PlantError(f"{name}: must be a finite number >= 0 {unit}, got {v!r}")
            object.__setattr__(self, name, float(v))
        if self.dropout_end < self.dropout_start:
            raise PlantError(
                f"dropout_end: must be >= dropout_start ({self.dropout_start} s), got {self.dropout_end} s"
            )
        g = self.gyro_bias
        if g is not None:
            g = _as_tuple("gyro_bias", g, "float")
            if len(g) != 3:
                raise PlantError(f"gyro_bias: must have 3 values (base frame, rad/s), got {len(g)}")
            object.__setattr__(self, "gyro_bias", g)
        lat = self.latency_steps
        if lat is not None:
            if isinstance(lat, bool) or not isinstance(lat, (int, np.integer)) or not 0 <= lat <= _LATENCY_MAX:
                raise PlantError(
                    f"latency_steps: must be a whole number of plant steps in 0..{_LATENCY_MAX}, got {lat!r}"
                )
            object.__setattr__(self, "latency_steps", int(lat))
        ch = self.dropout_channel
        if not isinstance(ch, str):
            raise PlantError(f"dropout_channel: must be a string such as 'qd[3]' ('' = none), got {ch!r}")
        if ch:
            _dropout_parse(ch, None)
        hp = self.hardware_profile
        if hp not in PROFILE_NAMES:
            raise PlantError(f"hardware_profile: must be one of {', '.join(PROFILE_NAMES)}, got {hp!r}")

    def _check_drive(self):
        """Range checks of the drive fields (one-line :class:`PlantError` naming the field)."""
        for name, unit in _DRIVE_JOINT_FIELDS.items():
            v = getattr(self, name)
            if v is None:
                continue
            u = f" {unit}" if unit else ""
            v = _as_tuple(name, v, "float")
            if name == "gear_ratio" and any(x <= 0.0 for x in v):
                raise PlantError(f"gear_ratio: must contain finite numbers > 0, got {v}")
            if name != "gear_ratio" and any(x < 0.0 for x in v):
                raise PlantError(f"{name}: must contain finite numbers >= 0{u}, got {v}")
            object.__setattr__(self, name, v)
        fc, fs = self.friction_coulomb, self.friction_static
        if fs is not None and fc is not None and len(fs) == len(fc):
            if any(s != 0.0 and s < c for s, c in zip(fs, fc)):
                raise PlantError(
                    f"friction_static: must be 0 (= friction_coulomb) or >= friction_coulomb {fc} N.m, got {fs}"
                )
        for name, lo, unit, inf_ok in (
            ("torque_bandwidth_hz", "> 0", "Hz (inf = off)", True),
            ("ripple_fraction", ">= 0", "(0 = off)", False),
            ("ripple_periods_per_rev", "> 0", "per motor revolution", False),
        ):
            v = getattr(self, name)
            if v is None and name != "ripple_periods_per_rev":
                continue  # not set: the profile's value, else the default (resolved)
            ok = not isinstance(v, bool) and isinstance(v, (int, float, np.integer, np.floating))
            if ok:
                x = float(v)
                ok = (x == math.inf and inf_ok or math.isfinite(x)) and (x > 0.0 if lo == "> 0" else x >= 0.0)
            if not ok:
                kind = "a number" if inf_ok else "a finite number"
                raise PlantError(f"{name}: must be {kind} {lo} {unit}, got {v!r}")
            object.__setattr__(self, name, float(v))

    @property
    def drive_on(self):
        """True if the torque loop or the ripple is on (the active joints' torque goes through the drive)."""
        bw, rip = self.torque_bandwidth_hz, self.ripple_fraction
        return (bw is not None and bw != math.inf) or (rip or 0.0) > 0.0

    @property
    def measurement_on(self):
        """True if any joint measurement noise or quantisation is on."""
        return any((getattr(self, name) or 0.0) > 0.0 for name in _MEAS_FIELDS)

    @property
    def sensing_pipeline_on(self):
        """True if the per-step sensing chain runs (resolver, rate filter, latency or dropout)."""
        return bool(
            self.resolver_bits
            or (self.rate_filter_hz is not None and math.isfinite(self.rate_filter_hz))
            or self.latency_steps
            or self.dropout_channel
        )

    def resolved(self, n, n_bodies):
        """Copy with every ``None`` replaced by its default, lengths checked.

        Parameters
        ----------
        n : int
            Number of arm joints of the model.
        n_bodies : int
            Number of bodies including the base.

        Raises
        ------
        PlantError
            A field of the wrong length.
        """
        kw = {}
        for name in _JOINT_FIELDS:
            v = getattr(self, name)
            if v is None:
                if name == "free_swinging":
                    v = (False,) * n
                elif name == "q0":
                    v = DEFAULT_Q0 if n == len(DEFAULT_Q0) else (0.0,) * n
                else:
                    v = (0.0,) * n
            elif len(v) != n:
                raise PlantError(f"{name}: needs one value per arm joint ({n}), got {len(v)}")
            kw[name] = v
        # precedence: explicit value > profile > default (a profile fills only fields left at None)
        prof = profile_fields(self.hardware_profile, n, self.step_size)
        for name in _DRIVE_JOINT_FIELDS:
            v = getattr(self, name)
            if v is None:
                v = prof.get(name, (1.0 if name == "gear_ratio" else 0.0,) * n)
            elif len(v) != n:
                raise PlantError(f"{name}: needs one value per arm joint ({n}), got {len(v)}")
            kw[name] = v
        fc, fs = kw["friction_coulomb"], kw["friction_static"]
        if any(s != 0.0 and s < c for s, c in zip(fs, fc)):
            raise PlantError(
                f"friction_static: must be 0 (= friction_coulomb) or >= friction_coulomb {fc} N.m, got {fs}"
            )
        for name in _BODY_FIELDS:
            v = getattr(self, name)
            if v is None:
                v = (1.0,) * n_bodies
            elif len(v) != n_bodies:
                raise PlantError(f"{name}: needs one value per body incl. the base ({n_bodies}), got {len(v)}")
            kw[name] = v
        fields = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        for name, v in prof.items():
            if name in fields and fields[name] is None and name not in kw:
                kw[name] = v
        for name, v in _SENSE_DEFAULTS.items():
            if name not in kw and fields[name] is None:
                kw[name] = v
        for name, v in _DRIVE_DEFAULTS.items():
            if name not in kw and fields[name] is None:
                kw[name] = v
        if self.dropout_channel:
            _dropout_parse(self.dropout_channel, n)
        return dataclasses.replace(self, **kw)
