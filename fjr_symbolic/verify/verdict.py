"""The verdict: one small record of whether a gains file is verified for (robot, law, dt, precision, sensors).

A gains file is **verified** for a robot, a law, a control period, a floating-point type and
the sensors the controller reads when every required obligation of ``fjr verify`` holds.
:func:`verdict` runs :func:`~fjr_symbolic.verify.verify` once for those keys and keeps the
record -- the SHA-256 of the robot file and of the gains file (hex), the law, dt, precision,
sensors, proxy scheme, set point, the failed obligations with their figure and fix, the
findings, the rows that do not apply, the workbench version -- in the disk cache
(``$FJR_CACHE_DIR/verdicts/``, one JSON file per key), so that ``fjr codegen``,
``fjr simulate --pil`` and ``fjr report`` get the same answer as ``fjr verify``, fast.

The cache key also holds the numeric settings (samples, seed, Newton cap, |theta'|_max) and a
digest of the workbench's own source, so that a record never outlives the code that made it.
A file's digest is the SHA-256 of its bytes when the object was loaded from that file
unchanged; otherwise (gains built in Python, the paper's gains continued to n != 2 joints) it
is the SHA-256 of the canonical text (``GainSet.to_toml()``, the robot's ``repr``), and the
record says so.
"""

from __future__ import annotations

import functools
import hashlib
import json
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from fjr_symbolic.conditions import Precision, Sensors
from fjr_symbolic.defaults import CONTROL_PERIOD, DTHETA_MAX
from fjr_symbolic.errors import FJRInputError
from fjr_symbolic.fileio import atomic_write, cache_dir
from fjr_symbolic.gains import GainSet, LawName, load_gains
from fjr_symbolic.laws import LawLike, ProxyScheme, law_name, law_spec
from fjr_symbolic.robot import Robot, UrdfRobotDescription, load_robot
from fjr_symbolic.verify.context import DEFAULT_SAMPLES, VerifyOptions
from fjr_symbolic.verify.report import VerificationReport
from fjr_symbolic.verify.run import verify
from fjr_symbolic.version import __version__

VERDICT_DIR = "verdicts"
"""Subdirectory of the cache directory holding the records."""


@dataclass(frozen=True)
class Digest:
    """The SHA-256 of an input and what was hashed."""

    sha256: str
    """64 hex digits."""
    what: str
    """``"file <base name>"`` or ``"canonical ... (not a file)"`` (no directories: generated files stay
    the same wherever the inputs live)."""


def file_digest(path: str | Path) -> str:
    """SHA-256 (hex) of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _text_digest(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def gains_digest(gains: GainSet) -> Digest:
    """The gains file's SHA-256 when ``gains`` is that file's content unchanged, else that of ``to_toml()``."""
    src = Path(gains.source)
    try:
        if src.is_file() and load_gains(src) == gains:
            return Digest(file_digest(src), f"file {src.name}")
    except (FJRInputError, OSError):
        pass
    return Digest(_text_digest(gains.to_toml()), "canonical gains TOML (not a file)")


def robot_digest(robot: Robot) -> Digest:
    """The robot file's SHA-256 when ``robot`` is that file's content unchanged, else that of its ``repr``
    (a URDF-backed robot's record also names the URDF's digest)."""
    src = Path(robot.source)
    try:
        if src.is_file() and load_robot(src) == robot:
            extra = f", URDF {robot.digest}" if isinstance(robot, UrdfRobotDescription) else ""
            return Digest(file_digest(src), f"file {src.name}{extra}")
    except (FJRInputError, OSError):
        pass
    return Digest(_text_digest(repr(robot)), "canonical robot description (not a file)")


@functools.lru_cache(maxsize=1)
def code_digest() -> str:
    """A digest of the workbench's Python source (a cached verdict is only reused by the same code)."""
    root = Path(str(resources.files("fjr_symbolic")))
    h = hashlib.sha256(__version__.encode())
    for path in sorted(root.rglob("*.py")):
        h.update(str(path.relative_to(root)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


@dataclass(frozen=True)
class Failure:
    """One failed obligation (or finding) as the record keeps it."""

    name: str
    """Obligation name."""
    equation: str
    """Its equation."""
    figure: str
    """The headline figure."""
    fix: str = ""
    """What to change."""

    def line(self) -> str:
        """``name (equation): figure; fix: ...``."""
        return f"{self.name} ({self.equation}): {self.figure}" + (f"; fix: {self.fix}" if self.fix else "")


@dataclass(frozen=True)
class Verdict:
    """Whether a gains file is verified for (robot, law, dt, precision, sensors): the record."""

    robot: str
    """Robot name."""
    robot_sha256: str
    """SHA-256 of the robot file (hex)."""
    robot_hashed: str
    """What :attr:`robot_sha256` is the digest of."""
    gains_sha256: str
    """SHA-256 of the gains file (hex)."""
    gains_hashed: str
    """What :attr:`gains_sha256` is the digest of."""
    law: str
    """The law's name (a built-in law's, or the name a law file gives)."""
    dt: float
    """Control period [s]."""
    precision: Precision
    """Floating-point type of the build."""
    sensors: Sensors
    """What the controller reads."""
    scheme: ProxyScheme
    """Proxy discretisation."""
    qd: tuple[float, ...]
    """Set point of the step and the linearisation [rad]."""
    passed: bool
    """Every required obligation holds."""
    failed: tuple[Failure, ...]
    """The required obligations that failed."""
    findings: tuple[Failure, ...]
    """The reported assumptions that do not hold (A3, the actuator bound)."""
    not_applicable: tuple[str, ...]
    """The rows that do not apply to the law or the build."""
    counted: str
    """``"31/31 obligations"``: passed of the counted ones."""
    version: str
    """``fjr-workbench <version>`` that made the record."""
    scope: str = ""
    """What the result covers when a finding limits it (empty otherwise)."""
    law_sha256: str = ""
    """SHA-256 of the law file (hex) for a user's law (``--law-file``); empty for a built-in law."""
    cached: bool = field(default=False, compare=False)
    """Read from the cache (not recomputed) in this process."""

    @property
    def result(self) -> str:
        """``VERIFIED`` or ``NOT VERIFIED``."""
        return "VERIFIED" if self.passed else "NOT VERIFIED"

    def keys_line(self) -> str:
        """``law pbc_lse, dt 0.001 s, precision double, sensors encoders, explicit proxy, q_d [..] rad``."""
        return (f"law {self.law}, dt {self.dt:g} s, precision {self.precision.value}, sensors "
                f"{self.sensors.value}, {self.scheme.value} proxy, q_d {list(self.qd)} rad")

    def record_lines(self) -> list[str]:
        """The record as lines for a generated file's header (digests in hex, keys, result)."""
        lines = [f"fjr verify record ({self.version}):",
                 f"  robot file SHA-256 {self.robot_sha256} ({self.robot}; {self.robot_hashed})",
                 f"  gains file SHA-256 {self.gains_sha256} ({self.gains_hashed})",
                 *([f"  law file SHA-256 {self.law_sha256}"] if self.law_sha256 else []),
                 f"  {self.keys_line()}",
                 f"  result: {self.result} ({self.counted})"]
        lines += [f"  FAILED {f.line()}" for f in self.failed]
        lines += [f"  finding (not required) {f.name} ({f.equation}): {f.figure}" for f in self.findings]
        if self.scope:
            lines.append(f"  scope: {self.scope}")
        if self.not_applicable:
            lines.append("  not applicable: " + ", ".join(self.not_applicable))
        return lines

    def stamp_fields(self) -> tuple[tuple[str, ...], bool, tuple[str, ...]]:
        """``(record lines, verified, failed lines)``: the fields of :class:`fjr_symbolic.codegen.VerdictStamp`."""
        return tuple(self.record_lines()), self.passed, tuple(f.line() for f in self.failed)

    def refusal(self) -> str:
        """One message naming each failed obligation, its figure and its fix (for a refused command)."""
        return (f"the gains are not verified for {self.robot} ({self.keys_line()}): "
                + "; ".join(f.line() for f in self.failed)
                + " (fjr verify prints the details; --allow-unverified writes anyway, marked UNVERIFIED)")

    def to_dict(self) -> dict:
        """The JSON form of the record (the cache file)."""
        def fail(f: Failure) -> dict:
            return {"name": f.name, "equation": f.equation, "figure": f.figure, "fix": f.fix}
        return {"robot": self.robot, "robot_sha256": self.robot_sha256, "robot_hashed": self.robot_hashed,
                "gains_sha256": self.gains_sha256, "gains_hashed": self.gains_hashed, "law": self.law,
                "law_sha256": self.law_sha256,
                "dt": self.dt, "precision": self.precision.value, "sensors": self.sensors.value,
                "scheme": self.scheme.value, "qd": list(self.qd), "passed": self.passed,
                "failed": [fail(f) for f in self.failed], "findings": [fail(f) for f in self.findings],
                "not_applicable": list(self.not_applicable), "counted": self.counted, "version": self.version,
                "scope": self.scope}

    @classmethod
    def from_dict(cls, d: dict, cached: bool = True) -> Verdict:
        """The record from :meth:`to_dict` (``KeyError``/``ValueError`` for a malformed one)."""
        def fail(x: dict) -> Failure:
            return Failure(str(x["name"]), str(x["equation"]), str(x["figure"]), str(x.get("fix", "")))
        return cls(robot=str(d["robot"]), robot_sha256=str(d["robot_sha256"]), robot_hashed=str(d["robot_hashed"]),
                   gains_sha256=str(d["gains_sha256"]), gains_hashed=str(d["gains_hashed"]), law=str(d["law"]),
                   law_sha256=str(d.get("law_sha256", "")),
                   dt=float(d["dt"]), precision=Precision(d["precision"]), sensors=Sensors(d["sensors"]),
                   scheme=ProxyScheme(d["scheme"]), qd=tuple(float(x) for x in d["qd"]), passed=bool(d["passed"]),
                   failed=tuple(fail(x) for x in d["failed"]), findings=tuple(fail(x) for x in d["findings"]),
                   not_applicable=tuple(str(x) for x in d["not_applicable"]), counted=str(d["counted"]),
                   version=str(d["version"]), scope=str(d.get("scope", "")), cached=cached)


def _law_digest(options: VerifyOptions) -> str:
    """SHA-256 of a user's law file (empty for a built-in law)."""
    law = options.law_name
    return "" if isinstance(law, LawName) else (law.digest or "")


def verdict_from_report(report: VerificationReport, robot: Robot, gains: GainSet, options: VerifyOptions,
                        qd: tuple[float, ...], sensors: Sensors) -> Verdict:
    """The record of a report already computed for ``robot``, ``gains`` and ``options``."""
    rd, gd = robot_digest(robot), gains_digest(gains)
    counted = [o for o in report.obligations if o.required and not o.by_construction and o.applies]
    return Verdict(robot=report.robot, robot_sha256=rd.sha256, robot_hashed=rd.what, gains_sha256=gd.sha256,
                   gains_hashed=gd.what, law=law_name(options.law_name), law_sha256=_law_digest(options),
                   dt=float(options.dt), precision=options.precision,
                   sensors=sensors, scheme=options.scheme, qd=tuple(float(x) for x in qd), passed=report.passed,
                   failed=tuple(Failure(o.name, o.equation, o.headline, o.fix) for o in report.failed),
                   findings=tuple(Failure(o.name, o.equation, o.headline, o.fix) for o in report.findings),
                   not_applicable=tuple(o.name for o in report.not_applicable),
                   counted=f"{sum(o.passed for o in counted)}/{len(counted)} obligations",
                   version=f"fjr-workbench {__version__}", scope=report.scope_note())


def _key(robot: Robot, gains: GainSet, options: VerifyOptions, qd: tuple[float, ...], sensors: Sensors) -> str:
    rd, gd = robot_digest(robot), gains_digest(gains)
    content = {"robot": rd.sha256, "urdf": getattr(robot, "digest", ""), "gains": gd.sha256,
               "law": law_name(options.law_name), "law_sha256": _law_digest(options), "dt": repr(float(options.dt)),
               "precision": options.precision.value,
               "sensors": sensors.value, "scheme": options.scheme.value, "qd": [repr(float(x)) for x in qd],
               "samples": options.samples, "seed": options.seed, "newton_max_iter": options.newton_max_iter,
               "dtheta_max": repr(float(options.dtheta_max)), "duration": repr(float(options.precision_duration)),
               "code": code_digest()}
    return hashlib.sha256(json.dumps(content, sort_keys=True).encode()).hexdigest()


def verdict(robot: Robot, gains: GainSet, law: LawLike = LawName.PBC_LSE, dt: float = CONTROL_PERIOD,
            precision: Precision | str = Precision.DOUBLE, sensors: Sensors | str | None = None,
            scheme: ProxyScheme | str = ProxyScheme.EXPLICIT, qd: tuple[float, ...] | None = None,
            samples: int = DEFAULT_SAMPLES, seed: int = 0, newton_max_iter: int | None = None,
            dtheta_max: float = DTHETA_MAX, cache: bool = True,
            report: VerificationReport | None = None) -> Verdict:
    """The verdict for (robot, gains, law, dt, precision, sensors): from the cache, or by running ``verify``.

    Parameters
    ----------
    robot, gains
        The robot description and the gains set (their files' SHA-256 are the record's keys).
    law, dt, precision, sensors, scheme, qd
        What is verified: the law, the control period [s], the build's floating-point type, what the
        controller reads (``None``: the robot file's ``[sensors]``, exact state without them), the
        proxy scheme, the set point [rad] (``None``: the paper's, continued per joint).
    samples, seed, newton_max_iter, dtheta_max
        The settings of ``fjr verify`` (its defaults give the record every command shares).
    cache : bool
        Read and write ``$FJR_CACHE_DIR/verdicts/`` (False: always recompute, write nothing).
    report : VerificationReport, optional
        A report just computed for exactly these keys (``fjr verify`` passes its own): recorded, not recomputed.

    Raises
    ------
    FJRInputError
        For gains that do not fit the robot, or bad options (as :func:`~fjr_symbolic.verify.verify`).
    """
    return verdict_and_report(robot, gains, law, dt, precision, sensors, scheme, qd, samples, seed, newton_max_iter,
                              dtheta_max, cache, report)[0]


def verdict_and_report(robot: Robot, gains: GainSet, law: LawLike = LawName.PBC_LSE,
                       dt: float = CONTROL_PERIOD,
            precision: Precision | str = Precision.DOUBLE, sensors: Sensors | str | None = None,
            scheme: ProxyScheme | str = ProxyScheme.EXPLICIT, qd: tuple[float, ...] | None = None,
            samples: int = DEFAULT_SAMPLES, seed: int = 0, newton_max_iter: int | None = None,
            dtheta_max: float = DTHETA_MAX, cache: bool = True,
            report: VerificationReport | None = None) -> tuple[Verdict, VerificationReport | None]:
    """:func:`verdict`, and the full report when one was computed (``None`` when the record came from the cache)."""
    spec = law_spec(law)
    options = VerifyOptions(samples=samples, seed=seed, law_name=spec if spec.file is not None else LawName(spec.name),
                            dt=dt, precision=Precision(precision),
                            sensors=None if sensors is None else Sensors(sensors), scheme=ProxyScheme(scheme),
                            newton_max_iter=newton_max_iter, dtheta_max=dtheta_max, qd=qd)
    if qd is None:
        qd = tuple(round(0.6 - 0.1 * i, 10) for i in range(robot.n))
    resolved = (Sensors(sensors) if sensors is not None else
                Sensors.EXACT if robot.sensors is None else Sensors.ENCODERS)
    path = cache_dir() / VERDICT_DIR / f"{_key(robot, gains, options, qd, resolved)}.json"
    if cache and report is None and path.is_file():
        try:
            return Verdict.from_dict(json.loads(path.read_text(encoding="utf-8"))), None
        except (OSError, KeyError, ValueError, TypeError):
            pass                                           # a damaged record is recomputed
    rep = report if report is not None else verify(robot, gains, options)
    out = verdict_from_report(rep, robot, gains, options, qd, resolved)
    if cache:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            atomic_write(path, json.dumps(out.to_dict(), indent=1) + "\n", "<verdict cache>")
        except (OSError, FJRInputError):
            pass                                           # an unwritable cache only costs time
    return out, rep
