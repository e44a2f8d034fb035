"""The FMU instance wrapper of the masters: extraction, fmpy's ``FMU2Slave``, status checks, logs.

:class:`FmuInstance` extracts an FMU once per process (keyed by path, mtime and size), reads its
modelDescription, instantiates it with a logger callback (logging is always on: pythonfmu 0.7
forwards nothing otherwise) and turns every non-OK FMI status into a recorded Warning or an
:class:`FmiStatusError` carrying the FMU's logged reason.
"""

from __future__ import annotations

import atexit
import ctypes
import hashlib
import shutil
import tempfile
from pathlib import Path

import numpy as np

from ..errors import FreeswingError, FreeswingInputError

__all__ = [
    "FmuInstance",
    "FmiStatusError",
    "CosimError",
    "CosimInitError",
    "resolve_fmus",
    "PLANT_MODEL",
    "PLANT_SENSING",
    "truth_is_measured",
]

_STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")


class CosimError(FreeswingError, RuntimeError):
    """An FMI call failed outside stepping (instantiation, termination)."""


class CosimInitError(FreeswingInputError):
    """An FMU rejected its parameters at initialisation (the message holds its logged reason)."""


# ----------------------------------------------------------------------------- FMU files
_EXTRACTED: dict = {}
_DIGESTS: dict = {}  # (path, mtime_ns, size) -> sha256 of the FMU file
_TMP_ROOT = None
_LEAKED: list = []  # instances that returned fmi2Fatal (never freed, see close())


def _cleanup():
    if _TMP_ROOT is not None:
        shutil.rmtree(_TMP_ROOT, ignore_errors=True)


def _extract(path: Path):
    """Unzip an FMU once per process (keyed by content): (unzip dir, model description, sha256)."""
    global _TMP_ROOT
    from fmpy import extract, read_model_description

    st = path.stat()
    stamp = (str(path.resolve()), st.st_mtime_ns, st.st_size)
    digest = _DIGESTS.get(stamp)
    if digest is None:  # (an FMU file is hashed once per process)
        digest = _DIGESTS[stamp] = hashlib.sha256(path.read_bytes()).hexdigest()
    hit = _EXTRACTED.get(digest)
    if hit is not None and Path(hit[0]).is_dir():
        return hit
    if _TMP_ROOT is None:
        _TMP_ROOT = tempfile.mkdtemp(prefix="freeswing-fmus-")
        atexit.register(_cleanup)
    unzip = extract(str(path), unzipdir=str(Path(_TMP_ROOT) / digest[:16]))
    md = read_model_description(str(path))
    _EXTRACTED[digest] = (unzip, md, digest)
    return _EXTRACTED[digest]


def resolve_fmus(fmu_dir=None) -> tuple:
    """Paths of the plant and controller FMUs: from ``fmu_dir``, else built / cached.

    Raises
    ------
    FreeswingInputError
        If ``fmu_dir`` lacks one of the FMUs.
    """
    from ..fmu.build import CONTROLLER_FMU, PLANT_FMU, build_fmus

    if fmu_dir is None:
        res = build_fmus()
        return res.plant, res.controller
    d = Path(fmu_dir)
    out = []
    for name in (PLANT_FMU, CONTROLLER_FMU):
        p = d / name
        if not p.is_file():
            raise FreeswingInputError(f"{d}: FMU {name} not found; allowed: a directory written by 'freeswing build'")
        out.append(p)
    return tuple(out)


# ----------------------------------------------------------------------------- the plant's truth
#: modelName of the freeswing plant FMU (the one whose parameters :func:`truth_is_measured` knows)
PLANT_MODEL = "FreeFloatingManipulator"
#: the plant FMU's parameters that make a measured output differ from its truth, each with its
#: "exact" value: every sensing field (quantisation, noise, resolver, rate filter, star tracker,
#: gyro, latency; 0 = off), the dropout channel ('' = none) and the profile that fills the fields
#: left at their start values ("ideal" fills none: the arm's defaults, exact sensing)
PLANT_SENSING = {
    "encoder_resolution": 0.0,
    "encoder_noise": 0.0,
    "rate_resolution": 0.0,
    "rate_noise": 0.0,
    "resolver_bits": 0.0,
    "rate_filter_hz": 0.0,
    "base_att_noise": 0.0,
    "gyro_noise": 0.0,
    "gyro_bias[1]": 0.0,
    "gyro_bias[2]": 0.0,
    "gyro_bias[3]": 0.0,
    "latency_steps": 0.0,
    "dropout_channel": "",
    "hardware_profile": "ideal",
}


def truth_is_measured(params: dict, model_description) -> bool:
    """True when the plant FMU's measured outputs ``q``, ``qd``, ``base_quat``, ``base_omega`` are
    guaranteed to equal its truth outputs ``q_true`` ... at every step: the FMU is the freeswing
    plant (:data:`PLANT_MODEL`) and every :data:`PLANT_SENSING` parameter, as the master sets it
    (``params``) or else at its start value in ``model_description``, has its exact value. False
    whenever one of them is missing or anything else is set.
    """
    if getattr(model_description, "modelName", None) != PLANT_MODEL:
        return False
    starts = {v.name: v.start for v in model_description.modelVariables}
    for name, exact in PLANT_SENSING.items():
        if name not in starts:
            return False
        value = params.get(name, starts[name])
        try:
            same = str(value) == exact if isinstance(exact, str) else float(value) == exact
        except (TypeError, ValueError):
            return False
        if not same:
            return False
    return True


# ----------------------------------------------------------------------------- one instance
class FmuInstance:
    """One FMU instance on fmpy's ``FMU2Slave`` with status checks and captured log messages.

    Parameters
    ----------
    path : path
        The ``.fmu`` file (extracted once per process).
    name : str
        Instance name.
    """

    def __init__(self, path, name: str):
        from fmpy.fmi2 import (
            FMU2Slave,
            calloc,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
            free,
        )

        self.path = Path(path)
        self.name = name
        self.unzipdir, self.md, self.sha256 = _extract(self.path)
        self.logs: list = []  # (status, category, message)
        self.log_count = np.zeros(1, dtype=np.int64)  # len(logs), readable by compiled code
        self.fatal = False
        self._alive = False
        self._vars = {v.name: v for v in self.md.modelVariables}
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(self._on_log)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        # No fmpy.logging.addLoggerProxy: its native proxy keeps ONE global Python logger (the
        # last registered), so with two instances every message would land in the last one's
        # log. pythonfmu passes each message as the format string without arguments, so the
        # callback can take it as it is.
        self._callbacks = cb
        self.fmu = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=self.unzipdir,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        try:
            self.fmu.instantiate(callbacks=cb, loggingOn=True)
        except Exception as exc:
            self.fmu.freeLibrary()
            raise CosimError(f"{name}: fmi2Instantiate failed: {self.last_message() or exc}") from None
        self._alive = True
        self.c = self.fmu.component

    def _on_log(self, env, instance, status, category, message):
        msg = message.decode("utf-8", "replace") if message else ""
        cat = category.decode("utf-8", "replace") if category else ""
        self.logs.append((int(status), cat, msg))
        self.log_count[0] += 1

    def last_message(self, min_status: int = 1) -> str:
        """The most recent log message of at least ``min_status`` (one line), or ''."""
        for status, _cat, msg in reversed(self.logs):
            if status >= min_status:
                first = msg.strip().splitlines()
                return first[0] if first else ""
        return ""

    def reason(self, since: int = 0) -> str:
        """The messages of status Discard or worse logged since log index ``since``, first lines
        joined; pythonfmu's generic "Fatal py exception" line only if nothing else was logged."""
        msgs = []
        for status, _cat, msg in self.logs[since:]:
            first = msg.strip().splitlines()
            if status >= 2 and first:
                msgs.append(first[0])
        own = [m for m in msgs if not m.startswith("Fatal py exception encountered")]
        return " | ".join(own or msgs)

    def warnings(self) -> list:
        return [m for s, _c, m in self.logs if s == 1]

    # --- calls with status checks -------------------------------------------------------
    def call(self, what: str, fn, *args) -> int:
        """Call an fmi2 function; raise :class:`FmiStatusError` on Discard/Error/Fatal."""
        from fmpy.fmi1 import FMICallException

        mark = len(self.logs)
        try:
            status = fn(*args)
        except FMICallException as exc:
            if exc.status >= 4:
                self.fatal = True
            raise FmiStatusError(self.name, what, exc.status, self.reason(mark)) from None
        if status == 1:
            self.logs.append((1, "master", f"{what} returned fmi2Warning"))
        return status

    def vr(self, name: str) -> int:
        try:
            return self._vars[name].valueReference
        except KeyError:
            raise FreeswingInputError(f"{self.path.name}: no variable {name!r}") from None

    def names(self, base: str) -> list:
        return [v.name for v in self.md.modelVariables if v.name.partition("[")[0] == base]

    def initialize(self, params: dict, start_time: float = 0.0) -> None:
        """setupExperiment, enterInitializationMode, set ``params``, exitInitializationMode.

        Raises
        ------
        CosimInitError
            If the FMU rejects a parameter (message: the FMU's logged reason).
        """
        f, c = self.fmu, self.c
        try:
            self.call("fmi2SetupExperiment", f.fmi2SetupExperiment, c, 0, 0.0, start_time, 0, 0.0)
            self.call("fmi2EnterInitializationMode", f.fmi2EnterInitializationMode, c)
            by_type: dict[str, tuple[list, list]] = {}
            for name, value in params.items():
                v = self._vars.get(name)
                if v is None:
                    raise FreeswingInputError(f"{self.path.name}: no parameter {name!r}")
                by_type.setdefault(v.type, ([], []))
                by_type[v.type][0].append(v.valueReference)
                by_type[v.type][1].append(value)
            for typ, (vrs, vals) in by_type.items():
                n = len(vrs)
                vr_arr = (ctypes.c_uint * n)(*vrs)
                if typ == "Real":
                    self.call("fmi2SetReal", f.fmi2SetReal, c, vr_arr, n, (ctypes.c_double * n)(*vals))
                elif typ == "Integer":
                    self.call("fmi2SetInteger", f.fmi2SetInteger, c, vr_arr, n, (ctypes.c_int * n)(*vals))
                elif typ == "Boolean":
                    self.call(
                        "fmi2SetBoolean",
                        f.fmi2SetBoolean,
                        c,
                        vr_arr,
                        n,
                        (ctypes.c_int * n)(*[1 if x else 0 for x in vals]),
                    )
                else:
                    self.call(
                        "fmi2SetString",
                        f.fmi2SetString,
                        c,
                        vr_arr,
                        n,
                        (ctypes.c_char_p * n)(*[str(x).encode("utf-8") for x in vals]),
                    )
            mark = len(self.logs)
            self.call("fmi2ExitInitializationMode", f.fmi2ExitInitializationMode, c)
            errors = [m for s_, _c, m in self.logs[mark:] if s_ >= 3]
            if errors:
                # the freeswing FMUs report rejected parameters by an Error-status message at
                # exitInitializationMode (pythonfmu 0.7.0 cannot return fmi2Error safely)
                raise FmiStatusError(self.name, "fmi2ExitInitializationMode", 3, self.reason(mark))
        except FmiStatusError as exc:
            raise CosimInitError(
                f"{self.path.name} ({self.name}): {exc.call} returned {_STATUS[exc.status]}: "
                f"{exc.message or 'no reason logged'}"
            ) from None

    def close(self) -> None:
        """Terminate and free the instance; never raises.

        After fmi2Fatal nothing is called (FMI 2.0: the instance is unusable), not even
        fmi2FreeInstance: with pythonfmu 0.7.0 it would double-free Python objects and crash the
        process. The instance is leaked instead.
        """
        if not self._alive:
            return
        self._alive = False
        if self.fatal:
            _LEAKED.append(self)  # keep the callbacks alive as long as the library is
            return
        try:
            try:
                self.call("fmi2Terminate", self.fmu.fmi2Terminate, self.c)
            except FmiStatusError:
                if self.fatal:
                    _LEAKED.append(self)
                    return
            self.fmu.freeInstance()
        except Exception:
            pass


class FmiStatusError(FreeswingError):
    """Discard / Error / Fatal from one FMI call."""

    def __init__(self, instance: str, call: str, status: int, message: str):
        super().__init__(f"{instance}: {call} returned {_STATUS[min(status, 5)]}: {message}")
        self.instance, self.call, self.status, self.message = instance, call, status, message


class _Port:
    """Preallocated ctypes buffers for one block of Real (or Integer) variables."""

    def __init__(self, inst: FmuInstance, names: list, ctype=ctypes.c_double):
        self.n = len(names)
        self.vr = (ctypes.c_uint * self.n)(*[inst.vr(x) for x in names])
        self.buf = (ctype * self.n)()
        self.view = np.ctypeslib.as_array(self.buf)


def _raw_function(inst: FmuInstance, name: str):
    """The FMU's ``name`` as a bare ctypes function (no fmpy wrapper) returning the fmi2Status
    as an int. It has no argtypes: the caller passes ctypes objects (``c_void_p`` addresses,
    ``c_size_t``, ``c_double``, ``c_int``), built once where they are constant, so a call
    converts nothing.

    The prototype keeps the GIL during the call (``PYFUNCTYPE``): a pythonfmu FMU takes it
    right back (PyGILState_Ensure), so releasing it only costs a lock round trip per call; any
    other FMU is still correct, it just cannot run in parallel with Python threads."""
    fn = inst.fmu._functions[name]
    addr = ctypes.cast(fn, ctypes.c_void_p).value
    assert addr is not None  # a loaded FMU's function is never NULL
    raw = ctypes.PYFUNCTYPE(ctypes.c_int)(addr)
    raw.argtypes = None  # type: ignore[assignment]  # ctypes takes None (no conversion); typeshed allows only a sequence
    return raw


def _on_status(inst: FmuInstance, what: str, status: int, mark: int) -> None:
    """Non-OK status of a raw call: a Warning is recorded; Discard or worse raises
    :class:`FmiStatusError` with the messages logged since ``mark`` (as :meth:`FmuInstance.call`)."""
    if status == 1:
        inst.logs.append((1, "master", f"{what} returned fmi2Warning"))
        return
    if status >= 4:
        inst.fatal = True
    raise FmiStatusError(inst.name, what, status, inst.reason(mark))


def _stop_reason(exc: FmiStatusError, t: float) -> str:
    return (
        f"{_STATUS[min(exc.status, 5)]}: {exc.instance} {exc.call} at t={t:.6g} s: {exc.message or 'no reason logged'}"
    )
