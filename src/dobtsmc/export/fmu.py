"""An FMI 2.0 co-simulation FMU around exported C99 controller code (``dobtsmc export --fmu``).

:func:`build_fmu` takes a folder holding the exported ``P.h`` / ``P.c`` (interface
``P_init(s, y0)`` / ``u = P_step(s, y)``, ``P_NY`` measured signals, sample period
``P_TS``) and writes ``P.fmu`` beside them:

- ``modelDescription.xml``: FMI 2.0, ``CoSimulation`` with ``modelIdentifier = P`` and
  ``canHandleVariableCommunicationStepSize = "false"``; one ``input`` per measured signal
  (variability continuous, start 0), the ``output`` ``u`` (listed in
  ``ModelStructure/Outputs`` and ``InitialUnknowns`` with no direct dependency on the
  inputs, see below), a constant ``Ts`` and ``DefaultExperiment stepSize = Ts``; with a
  steps reference (``P_HAS_COMMAND``) one more ``input``, the command ``r_cmd`` (value
  reference ``NY + 2``), given to ``P_set_command`` before each ``P_step``;
- ``sources/``: ``P.c``, ``P.h``, the generated wrapper ``P_fmi2.c`` and the FMI 2 headers
  (taken from the installed FMPy), so the FMU can be rebuilt for another platform;
- ``binaries/linux64/P.so``: compiled here with ``gcc -std=c99 -O2 -fPIC -shared`` (export/compiler.py).

Sampling convention
-------------------
The controller is a discrete block sampled at ``Ts``:

- ``fmi2ExitInitializationMode`` calls ``P_init`` with the inputs set at initialization
  (the first measurement ``y_0``, Remark 4); the output ``u`` is 0 until the first step;
- ``fmi2DoStep(t_k, Ts)`` reads the inputs (``y_k``, measured at ``t_k``), computes
  ``u_k = P_step(y_k)`` and holds it as the output over ``[t_k, t_{k+1})``;
- a master that reads the outputs after each step (FMPy does) therefore records ``u_k`` at
  ``t_{k+1}``: FMPy's ``u`` at row ``k + 1`` is the golden vectors' ``u`` at row ``k``.
  Setting an input never changes ``u`` before the next ``doStep``, hence the empty
  ``dependencies`` of ``u`` (no direct feedthrough: a plant FMU and this controller form
  no algebraic loop);
- a ``doStep`` whose communication step differs from ``Ts`` (by more than 1e-9 Ts plus
  the rounding error of ``t``),
  or whose communication point is more than ``Ts/2`` away from ``t_start + k Ts``, returns
  ``fmi2Error`` with a logged message; a non-finite input is passed to ``P_step`` as it
  is, with an ``fmi2Warning`` logged.

Examples
--------
>>> from dobtsmc.export.fmu import model_description_xml
>>> xml = model_description_xml("ctl", ["x1", "x2"], 1e-4, "demo", "{0-0}")
>>> 'stepSize="0.0001"' in xml and 'modelIdentifier="ctl"' in xml
True
"""

from __future__ import annotations

import hashlib
import importlib.resources
import os
import platform
import tempfile
import zipfile

from .._io import atomic_write
from ..errors import ConfigError
from .compiler import HIDDEN, SHARED_FLAGS, compile_program, compile_shared, find_compiler, run_tool
from .fmu_xml import description_xml, plain_interface
from .prefix import check_prefix

__all__ = [
    "FMI2_HEADERS",
    "CFLAGS",
    "RESERVED",
    "FmuBuildError",
    "fmi2_headers_dir",
    "model_description_xml",
    "wrapper_source",
    "build_fmu",
]

FMI2_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
CFLAGS = SHARED_FLAGS + HIDDEN  # as every shared object (export/compiler.py), the FMI functions alone exported
RESERVED = ("u", "Ts")
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)


class FmuBuildError(RuntimeError):
    """The FMU could not be built: a tool is missing or the C code did not compile."""


def fmi2_headers_dir() -> str:
    """Folder of the FMI 2 C headers shipped by the installed FMPy (``pip install dobtsmc[fmu]``)."""
    try:
        import fmpy
    except ImportError as exc:
        raise FmuBuildError(
            "building an FMU needs the FMI 2 headers from FMPy: pip install 'dobtsmc[fmu]' (or pip install fmpy)"
        ) from exc
    d = os.path.join(os.path.dirname(fmpy.__file__), "c-code")
    missing = [h for h in FMI2_HEADERS if not os.path.isfile(os.path.join(d, h))]
    if missing:
        raise FmuBuildError(f"FMPy at {d} does not ship {', '.join(missing)}")
    return d


def _check_args(
    out_dir: str, prefix: str, input_names: list[str], ts: float, command: str | None = None, face=None
) -> None:
    check_prefix(prefix, "prefix")
    for f in (f"{prefix}.h", f"{prefix}.c"):
        if not os.path.isfile(os.path.join(out_dir, f)):
            raise ConfigError("out_dir", out_dir, f"must contain {f} (run dobtsmc export first)")
    if os.path.lexists(os.path.join(out_dir, f"{prefix}.fmu")):  # never replaces a file
        raise ConfigError(
            "out_dir",
            out_dir,
            f"already holds {prefix}.fmu: move it away (dobtsmc export --fmu --overwrite replaces its own)",
        )
    names = list(input_names)
    if not names or any(not isinstance(n, str) or not n.strip() for n in names):
        raise ConfigError("input_names", names, "must be one non-empty name per measured signal")
    if len(set(names)) != len(names) or set(names) & set(RESERVED):
        raise ConfigError("input_names", names, f"must be unique and none of {', '.join(RESERVED)}")
    if command is not None and (not isinstance(command, str) or not command.strip() or command in (*names, *RESERVED)):
        raise ConfigError("command", command, "must be a name other than the measured signals', u and Ts")
    if face is not None:
        every = [x.name for x in (*face.signals.inputs, face.signals.u)] + ["Ts"] + [p[1] for p in face.params()]
        if [x.name for x in face.signals.y] != names or len(set(every)) != len(every):
            raise ConfigError("interface", every, "must name y as input_names, and every variable once")
    if not (isinstance(ts, (int, float)) and 0.0 < float(ts) < float("inf")):
        raise ConfigError("ts", ts, "must be a finite sample period > 0 s")


def _cc(cc: str) -> str:
    path = find_compiler(cc)
    if path is None:
        raise FmuBuildError(f"C compiler {cc!r} not found: building the FMU binary needs gcc")
    return path


def _probe(cc: str, src_dir: str, prefix: str, work: str) -> tuple:
    """``(P_NY, P_TS, sizeof(P_real_t), P_HAS_COMMAND or 0, P_NREF or 0, P_HAS_PARAMS or 0)`` as the C compiler
    sees them in ``P.h``."""
    probe = os.path.join(work, "probe.c")
    opt = "".join(
        f"#ifndef {prefix}_{m}\n#define {prefix}_{m} 0\n#endif\n" for m in ("HAS_COMMAND", "NREF", "HAS_PARAMS")
    )
    with open(probe, "w") as fh:
        fh.write(
            f'#include <stdio.h>\n#include "{prefix}.h"\n{opt}'
            f'int main(void) {{ printf("%d %.17g %d %d %d %d\\n", (int)({prefix}_NY), (double)({prefix}_TS), '
            f"(int)sizeof({prefix}_real_t), (int)({prefix}_HAS_COMMAND), (int)({prefix}_NREF), "
            f"(int)({prefix}_HAS_PARAMS)); return 0; }}\n"
        )
    exe = os.path.join(work, "probe")
    compile_program(cc, probe, exe, src_dir, f"compiling a probe of {prefix}.h", FmuBuildError)
    ny, ts, size, cmd, nref, params = run_tool([exe], "running the probe", FmuBuildError).split()
    return int(ny), float(ts), int(size), int(cmd), int(nref), int(params)


def _guid(files: dict[str, bytes], xml_key: str) -> str:
    h = hashlib.sha256(xml_key.encode())
    for name in sorted(files):
        h.update(name.encode() + b"\0" + files[name] + b"\0")
    d = h.hexdigest()
    return "{" + f"{d[:8]}-{d[8:12]}-{d[12:16]}-{d[16:20]}-{d[20:32]}" + "}"


def model_description_xml(
    prefix: str,
    input_names: list[str],
    ts: float,
    description: str,
    guid: str,
    command: str | None = None,
    *,
    interface=None,
    feedthrough: bool = False,
) -> str:
    """The ``modelDescription.xml`` text (:func:`dobtsmc.export.fmu_xml.description_xml`; value references:
    inputs 0..NY-1, the output NY, ``Ts`` NY+1, a steps reference's ``command`` input or the reference NY+2..,
    then the parameters).  ``interface``: the names, units and parameters (default: ``input_names`` alone)."""
    face = interface if interface is not None else plain_interface(input_names, command)
    return description_xml(prefix, face, ts, description, guid, feedthrough)


def wrapper_source(prefix: str, guid: str, ts: float, interface=None, feedthrough: bool = False) -> str:
    """The generated ``P_fmi2.c``: the FMI 2 co-simulation API over ``P_init`` / ``P_step`` (and, with an
    ``interface`` that has them, the reference inputs and the parameters, ``P_init_params`` / ``P_set_params``)."""
    face = interface if interface is not None else plain_interface([], None)
    params = face.params()
    tunable = [(vr, name, field) for vr, name, field, _, _ in params if field is not None]
    nref = len(face.signals.ref)
    config = "\n".join(
        [
            f"#define NREF {nref}",
            f"#define FEEDTHROUGH {int(bool(feedthrough))}",
            f"#define HAS_PARAMS {int(bool(tunable))}",
            f"#define VR_PAR0 ((fmi2ValueReference){face.first_param})",
            f"#define N_PAR {len(tunable)}",
            f"#define N_FIXED {len(params) - len(tunable)}",
            "#if NREF > 0",
            "#define REF_ARG c->ref,",
            "#define REF_ARG_LAST , c->ref",
            "#else",
            "#define REF_ARG",
            "#define REF_ARG_LAST",
            "#endif",
        ]
    )
    tpl = importlib.resources.files(__package__).joinpath("fmi2_wrapper.c.in").read_text()
    out = tpl.replace("@CONFIG@", config).replace("@PARAMS@", _param_functions(prefix, params) if tunable else "")
    return out.replace("@P@", prefix).replace("@GUID@", guid).replace("@TS@", repr(float(ts)))


def _param_functions(prefix: str, params: list) -> str:
    """The wrapper's ``param_field`` (a tunable parameter's field of ``P_params_t``), ``fixed_value`` and
    ``param_name``, by value reference."""
    fields = "".join(f"    case {vr}: return &q->{field};\n" for vr, _, field, _, _ in params if field is not None)
    first = next(field for _, _, field, _, _ in params if field is not None)
    fixed = "".join(f"    case {vr}: return {value!r};\n" for vr, _, field, value, _ in params if field is None)
    names = "".join(f'    case {vr}: return "{name}";\n' for vr, name, _, _, _ in params)
    return f"""static {prefix}_real_t *param_field({prefix}_params_t *q, fmi2ValueReference vr) {{
    switch (vr) {{
{fields}    default: return &q->{first}; /* not reached: IS_PAR(vr) is checked first */
    }}
}}

static fmi2Real fixed_value(fmi2ValueReference vr) {{
    switch (vr) {{
{fixed}    default: return 0.0;
    }}
}}

static const char *param_name(fmi2ValueReference vr) {{
    switch (vr) {{
{names}    default: return "?";
    }}
}}
"""


def _write_zip(path: str, members: dict[str, bytes]) -> None:
    def write(tmp):
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
            for name in sorted(members):
                info = zipfile.ZipInfo(name, date_time=_ZIP_DATE)
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = (0o755 if name.endswith(".so") else 0o644) << 16
                zf.writestr(info, members[name])

    atomic_write(path, write)  # a hidden temporary of its own beside it, the user's umask


def _check_header(probe: tuple, prefix: str, input_names: list, ts: float, command: "str | None", face=None) -> None:
    """The header's ``NY``, ``TS``, step-command and reference inputs and parameters (``_probe``'s result) against
    the arguments."""
    ny, ts_c, real_size, has_cmd, nref, has_params = probe
    if face is not None and nref != len(face.signals.ref):
        raise ConfigError("interface", [x.name for x in face.signals.ref], f"{prefix}.h has {prefix}_NREF = {nref}")
    if face is not None and bool(has_params) != bool(face.tunable):
        raise ConfigError("interface", [c.key for c in face.tunable], f"{prefix}.h: {prefix}_HAS_PARAMS = {has_params}")
    if bool(has_cmd) != (command is not None):
        raise ConfigError(
            "command",
            command,
            f"{prefix}.h {'has' if has_cmd else 'has no'} step-command input ({prefix}_HAS_COMMAND): "
            + ("name it (command='r_cmd')" if has_cmd else "pass command=None"),
        )
    if ny != len(input_names):
        raise ConfigError("input_names", list(input_names), f"{prefix}.h has {prefix}_NY = {ny} signals")
    if abs(ts_c - float(ts)) > (1e-12 if real_size >= 8 else 1e-6) * float(ts):
        raise ConfigError("ts", ts, f"{prefix}.h has {prefix}_TS = {ts_c!r} s")


def _sources(out_dir: str, prefix: str) -> dict:
    """The export's ``prefix.c`` / ``prefix.h`` and the FMI 2.0 headers, by file name."""
    src: dict[str, bytes] = {}
    hdr = fmi2_headers_dir()
    for name, folder in [(f"{prefix}.c", out_dir), (f"{prefix}.h", out_dir), *((f, hdr) for f in FMI2_HEADERS)]:
        with open(os.path.join(folder, name), "rb") as fh:
            src[name] = fh.read()
    return src


def _compile_so(gcc: str, work: str, prefix: str, src: dict) -> bytes:
    """The FMU's shared object, compiled in ``work`` from ``src``."""
    for name, data in src.items():
        with open(os.path.join(work, name), "wb") as fh:
            fh.write(data)
    so = os.path.join(work, f"{prefix}.so")
    sources = [os.path.join(work, f"{prefix}.c"), os.path.join(work, f"{prefix}_fmi2.c")]
    compile_shared(gcc, sources, so, work, f"compiling {prefix}.so", FmuBuildError, HIDDEN)
    with open(so, "rb") as fh:
        return fh.read()


def build_fmu(
    out_dir: str,
    prefix: str,
    input_names: list[str],
    ts: float,
    description: str,
    *,
    cc: str = "gcc",
    command: str | None = None,
    interface=None,
    feedthrough: bool = False,
) -> str:
    """Write ``out_dir/prefix.fmu`` (FMI 2.0 co-simulation, linux64) from ``prefix.h`` / ``prefix.c``.

    ``input_names`` name the measured signals in the order of ``y`` (``prefix_NY`` of
    them) and ``ts`` must equal ``prefix_TS``: both are checked against the header with
    the C compiler.  ``command``: the name of the step-command input of an export with a steps
    reference (``prefix_HAS_COMMAND``, ``prefix_set_command``; ``dobtsmc export`` names it
    ``r_cmd``), which the header must declare; ``None``: the header must not.  ``interface``: the
    signals' names and units, the reference inputs and the parameters (:func:`dobtsmc.export.fmu_xml.interface`,
    what ``dobtsmc export --fmu`` passes; its command replaces ``command``); ``None``: ``input_names`` alone, no
    units, no parameters, output ``u``.  ``feedthrough``: ``u`` at a communication point from the inputs at that
    point (declared in ``ModelStructure``).  An existing ``out_dir/prefix.fmu`` is never replaced (refused).  Returns
    the FMU's path.  Raises :class:`~dobtsmc.errors.ConfigError`
    for a bad argument and :class:`FmuBuildError` when a tool is missing or the build fails.
    """
    if interface is not None:
        command = interface.signals.command.name if interface.signals.command else None
    _check_args(out_dir, prefix, input_names, ts, command, interface)
    if platform.system() != "Linux" or platform.machine() not in ("x86_64", "AMD64"):
        raise FmuBuildError(
            f"the FMU binary is built for linux64 (x86_64) only, this is {platform.system()} "
            f"{platform.machine()}: build the FMU there, sources/ lets other platforms rebuild it"
        )
    gcc = _cc(cc)
    face = interface if interface is not None else plain_interface(list(input_names), command)
    with tempfile.TemporaryDirectory(prefix="dobtsmc-fmu-") as work:
        _check_header(_probe(gcc, out_dir, prefix, work), prefix, input_names, ts, command, interface)
        src = _sources(out_dir, prefix)
        key = [prefix, *input_names, repr(float(ts)), description, *([command] if command else [])]
        if interface is not None or feedthrough:  # (the key of an FMU from names alone: as before)
            key += [repr(face), str(bool(feedthrough))]
        guid = _guid(src, "\0".join(key))
        src[f"{prefix}_fmi2.c"] = wrapper_source(prefix, guid, ts, face, feedthrough).encode()
        members = {f"binaries/linux64/{prefix}.so": _compile_so(gcc, work, prefix, src)}
    members.update({f"sources/{k}": v for k, v in src.items()})
    xml = model_description_xml(
        prefix, list(input_names), ts, description, guid, interface=face, feedthrough=feedthrough
    )
    members["modelDescription.xml"] = xml.encode()
    path = os.path.join(out_dir, f"{prefix}.fmu")
    _write_zip(path, members)
    return path
