"""The JSON schema of every ``--json`` output of the command line.

One JSON Schema document (draft 2020-12) with a definition per command
(:data:`COMMANDS`) and the shared conventions (``$defs``), built here and
written to ``docs/schema/synth.schema.json`` (see ``docs/json.md``):

- a controller is always ``{"num": [...], "den": [...], "ko": number | null}``
  (highest power first; ``ko`` the plant gain it is quoted for);
- a norm (``peak_sensitivity`` and the other keys of
  :data:`synth.core.serialize.NORM_KEYS`) is a number, or ``null`` when it is
  infinite, with a ``stable`` flag beside it saying whether the closed loop is
  stable; it is never the string ``"inf"``;
- the same key names the same quantity everywhere: ``problem`` (the problem's
  name), ``wall_time`` (seconds), ``best`` (the best point of a sweep).

Other non-finite numbers (a delay-margin ceiling with no bound, a zero at
infinity) are the strings ``"inf"``, ``"-inf"`` or ``"nan"`` (strict JSON).

:func:`validate` checks an output against the schema (needs the optional
``jsonschema`` package, part of the ``test`` extra).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from .core.serialize import NORM_KEYS
from .errors import SynthError

__all__ = ["SCHEMA_ID", "COMMANDS", "schema", "command_schema", "validate", "write_schema"]

SCHEMA_ID = "https://synth.invalid/schema/synth.schema.json"

#: The commands whose ``--json`` output has a definition (``reproduce`` describes its report.json).
COMMANDS = ("margin", "hmax", "hmax-curve", "sensor", "reduce", "design", "pareto", "batch", "results",
            "limits", "simulate", "reproduce")

_NUM = {"type": "number"}
_INT = {"type": "integer"}
_STR = {"type": "string"}
_BOOL = {"type": "boolean"}
_REF = lambda name: {"$ref": f"#/$defs/{name}"}  # noqa: E731


def _obj(required: dict[str, Any], optional: dict[str, Any] | None = None, *, closed: bool = False) -> dict:
    props = dict(required)
    props.update(optional or {})
    out: dict[str, Any] = {"type": "object", "required": sorted(required), "properties": props}
    if closed:
        out["additionalProperties"] = False
    return out


def _nullable(s: dict) -> dict:
    return {"anyOf": [s, {"type": "null"}]}


def _defs() -> dict:
    conventions_props = {k: _REF("norm") for k in sorted(NORM_KEYS)}
    conventions_props["controller"] = _nullable(_REF("controller"))
    return {
        "extended_number": {
            "description": "A number; the strings 'inf', '-inf', 'nan' for non-finite values that are not norms.",
            "anyOf": [_NUM, {"enum": ["inf", "-inf", "nan"]}],
        },
        "norm": {
            "description": "A norm such as ||S||_inf: a number, or null when infinite (closed loop unstable).",
            "type": ["number", "null"],
        },
        "controller": {
            "description": "A controller: coefficients highest power first, and the plant gain ko it is quoted for.",
            **_obj({"num": {"type": "array", "items": _NUM, "minItems": 1},
                    "den": {"type": "array", "items": _NUM, "minItems": 1},
                    "ko": {"type": ["number", "null"]}}, closed=True),
        },
        "interval": {"type": "array", "items": _REF("extended_number"), "minItems": 2, "maxItems": 2},
        "complex": {"type": "array", "items": _NUM, "minItems": 2, "maxItems": 2},
        "curve": {"type": "array", "items": {"type": ["number", "null"]}},
        "conventions": {
            "description": "Applies at every depth: a 'controller' is a controller or null, a norm a number or null.",
            "anyOf": [
                {"type": "object", "properties": conventions_props,
                 "additionalProperties": _REF("conventions")},
                {"type": "array", "items": _REF("conventions")},
                {"type": ["string", "number", "boolean", "null"]},
            ],
        },
    }


def _commands() -> dict[str, dict]:
    ext, norm, ctrl = _REF("extended_number"), _REF("norm"), _REF("controller")
    margin = _obj(
        {"problem": _STR, "ko": _NUM, "scale": _NUM, "controller": ctrl, "delay_margin": ext,
         "stable_at_zero": _BOOL, "unstable_poles_at_zero": _INT, "critical_frequency": {"type": ["number", "null"]},
         "crossings": {"type": "array", "items": _obj({"frequency": _NUM, "phase": _NUM, "delay": ext,
                                                      "direction": _INT, "period": ext})},
         "stability_intervals": _obj({"horizon": _NUM, "unstable_poles_at_zero": _INT,
                                      "intervals": {"type": "array", "items": _REF("interval")},
                                      "switches": {"type": "array"}, "switches_complete": _BOOL}),
         "peak_sensitivity": norm, "peak_frequency": {"anyOf": [ext, {"type": "null"}]}, "stable": _BOOL},
        {"with_delay": _obj({"delay": _NUM, "peak_sensitivity": norm,
                             "peak_frequency": {"anyOf": [ext, {"type": "null"}]}, "stable": _BOOL, "method": _STR}),
         "plot": _STR, "plant_set": {"type": "object"}},
    )
    hmax = _obj({"z": _NUM, "p1": _NUM, "p2": _NUM, "level": _NUM, "h_max": ext, "status": _STR, "reason": _STR,
                 "method": _STR, "gamma0": ext, "R_at_z": ext, "weight": {"type": "object"}},
                {"optimized_weight": {"type": "object"}})
    curve = _obj({"z": _REF("curve"), "h_max": _REF("curve"), "status": {"type": "array", "items": _STR},
                  "level": _NUM, "p1": _NUM, "p2": _NUM,
                  "best": _nullable(_obj({"z": _NUM, "h_max": ext, "level": _NUM, "interval": _REF("interval"),
                                          "at_boundary": _BOOL}))}, {"plot": _STR})
    sensor = _obj({"lr": {"type": "array", "items": _NUM}, "z": _REF("curve"), "h_max": _REF("curve"),
                   "status": {"type": "array", "items": _STR}, "level": _NUM, "p1": _NUM, "p2": _NUM,
                   "best": _obj({"lr": ext, "z": ext, "h_max": ext, "level": _NUM, "is_supremum": _BOOL})},
                  {"plot": _STR})
    reduced = {"controller": _nullable(ctrl), "controller_stable": _BOOL, "delay_margin": ext,
               "peak_sensitivity": norm, "stable": _BOOL, "intervals": {"type": "array", "items": _REF("interval")}}
    reduce = _obj({"status": _STR, "z": _NUM, "p1": _NUM, "p2": _NUM, "ko": _NUM, "method": _STR, "h": _NUM,
                   "dh": _NUM, "h_max": _NUM, "level": _NUM, "gamma_h": ext, "tau": _NUM,
                   "band": {"type": "array", "items": _NUM}, "rolled_off_level": ext, "allpass_residual": ext,
                   "entries": {"type": "array", "items": _obj(
                       {"order": _INT, "status": _STR, "ko": _NUM, "stable_at_zero": _BOOL, "fit_error": ext,
                        **reduced},
                       {"tuned": _obj({"gain": _NUM, **reduced})})}})
    design_fields = {"status": _STR, "reason": _STR, "controller": _nullable(ctrl), "delay_margin": ext,
                     "peak_sensitivity": norm, "stable": _BOOL}
    design = _obj({"problem": _STR, **design_fields, "ko": _NUM, "structure": _STR, "order": _INT,
                   "max_sensitivity": {"type": ["number", "null"]}, "sensitivity_floor": ext,
                   "frequency_scale": _NUM, "seeds": {"type": "array", "items": _STR}, "best_seed": _STR,
                   "starts": {"type": "array", "items": {"type": "object"}},
                   "verification": {"type": ["object", "null"]}, "settings": {"type": "object"},
                   "stats": {"type": "object"}, "stop_reason": _STR, "wall_time": _NUM})
    point = _obj({"bound": _NUM, **design_fields, "wall_time": _NUM})
    pareto = _obj({"problem": _STR, "order": _INT, "structure": _STR, "ko": _NUM, "sensitivity_floor": ext,
                   "wall_time": _NUM, "points": {"type": "array", "items": point},
                   "front": {"type": "array", "items": point}})
    batch = {"oneOf": [
        _obj({"suite": _STR, "store": _STR, "executor": _STR, "total": _INT, "skipped": _INT, "ran": _INT,
              "ok": _INT, "errors": _INT, "wall_time": _NUM, "status": _STR, "left": _INT,
              "failure": {"type": ["string", "null"]}}),
        _obj({"suite": _STR, "task": _STR, "total": _INT, "stored": _INT, "to_run": _INT, "store": _STR},
             closed=True),
    ]}
    run = _obj({"inputs_hash": _STR, "suite": {"type": ["string", "null"]}, "task": _STR,
                "problem": {"type": ["string", "null"]}, "status": {"enum": ["ok", "error"]},
                "error": {"type": ["string", "null"]}, "params": {"type": ["object", "null"]},
                "figures": {"type": ["object", "null"]}, "controller": _nullable(ctrl),
                "delay_margin": {"anyOf": [ext, {"type": "null"}]}, "peak_sensitivity": norm,
                "wall_time": {"type": ["number", "null"]}},
               {"controller_num": False, "controller_den": False, "controller_ko": False})
    results = _obj({"store": _STR, "count": _INT, "runs": {"type": "array", "items": run}})
    ceiling = _obj({"ceiling": ext, "lower": ext, "status": _STR, "binding": {"type": ["string", "null"]},
                    "reason": _STR})
    limits = _obj({"problem": _STR, "status": _STR, "rhp_poles": {"type": "array", "items": _REF("complex")},
                   "rhp_zeros": {"type": "array", "items": _REF("complex")},
                   "floors": _obj({k: _obj({"norm": _STR, "floor": ext, "method": _STR, "status": _STR})
                                   for k in ("sensitivity", "complementary", "control_sensitivity")}),
                   "ceiling": ceiling, "bounded_ceiling": _nullable(ceiling)})
    simulate = {"oneOf": [
        _obj({"problem": _STR, "status": _STR, "criterion": _STR, "delay": _NUM, "lr": _NUM, "duration": _NUM,
              "x0": {"type": "array", "items": _NUM, "minItems": 4, "maxItems": 4}, "peak_torque": ext,
              "controller": ctrl}),
        _obj({"problem": _STR, "delays": {"type": "array", "items": _NUM},
              "largest_angle": {"type": "array", "items": _NUM}, "delay_margin": ext, "lr": _NUM,
              "controller": ctrl}),
    ]}
    reproduce = {"type": "object", "minProperties": 1,
                 "additionalProperties": {"type": ["object", "array", "string", "number", "boolean", "null"]}}
    return {"margin": margin, "hmax": hmax, "hmax-curve": curve, "sensor": sensor, "reduce": reduce,
            "design": design, "pareto": pareto, "batch": batch, "results": results, "limits": limits,
            "simulate": simulate, "reproduce": reproduce}


def schema() -> dict:
    """The whole JSON Schema document: ``$defs`` holds the conventions and one entry per command.

    Returns
    -------
    dict
        A draft 2020-12 schema; the root accepts the output of any command.
    """
    defs = _defs()
    for name, s in _commands().items():
        defs[f"command:{name}"] = {"allOf": [s, _REF("conventions")]}
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": SCHEMA_ID,
        "title": "synth --json outputs",
        "description": "The JSON printed by 'synth COMMAND --json' (and reproduce's report.json); see docs/json.md.",
        "$defs": defs,
        "anyOf": [_REF(f"command:{name}") for name in COMMANDS],
    }


def command_schema(command: str) -> dict:
    """The schema of one command's output (the whole document, rooted at that command).

    Parameters
    ----------
    command : str
        One of :data:`COMMANDS`.

    Returns
    -------
    dict

    Raises
    ------
    SynthError
        For an unknown command.
    """
    if command not in COMMANDS:
        raise SynthError(f"no JSON schema for command {command!r} (known: {', '.join(COMMANDS)})")
    doc = schema()
    doc.pop("anyOf")
    doc["$ref"] = f"#/$defs/command:{command}"
    return doc


def validate(command: str, data: Any) -> None:
    """Check a command's JSON output against its schema.

    Parameters
    ----------
    command : str
        One of :data:`COMMANDS`.
    data : Any
        The parsed JSON (``json.loads`` of the command's output).

    Raises
    ------
    SynthError
        When ``jsonschema`` is not installed or the output does not match (the
        message names the first failing path).
    """
    try:
        import jsonschema
    except ImportError:
        raise SynthError("validating JSON output needs the jsonschema package (pip install jsonschema)") from None
    validator = jsonschema.Draft202012Validator(command_schema(command))
    errors = sorted(validator.iter_errors(data), key=lambda e: list(e.absolute_path))
    if errors:
        e = errors[0]
        where = "/".join(str(p) for p in e.absolute_path) or "(root)"
        raise SynthError(f"{command} --json output does not match the schema at {where}: {e.message[:300]}")


def write_schema(path: str | Path) -> Path:
    """Write :func:`schema` as indented JSON to ``path`` (``docs/schema/synth.schema.json``).

    Parameters
    ----------
    path : str or path-like
        The file to write.

    Returns
    -------
    pathlib.Path
    """
    p = Path(path)
    p.write_text(json.dumps(schema(), indent=2, sort_keys=True) + "\n", encoding="utf-8")
    return p
