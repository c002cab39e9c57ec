"""A study file, read and checked before anything runs (docs/explore.md).

Every mistake a study file can hold is found here, with the key that holds it, so a study
never fails after an hour of evaluations because of a typo in its last objective.
"""

from __future__ import annotations

import ast
import copy
import hashlib
import itertools
import json
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tessera

__all__ = [
    "StudyError",
    "Study",
    "Variable",
    "Objective",
    "Constraint",
    "METRICS",
    "SAMPLERS",
    "Expression",
]


class StudyError(tessera.InputError):
    """A study file (or dict) that cannot run: `key` is the dotted key that is wrong
    (`design.vary.amplitude`, `objectives[1].metric`...)."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(f"{key}: {message}" if key else message)
        self.key = key


# Metric name -> (analysis it needs, what it is). "generate" metrics come with every
# evaluation; the others run their analysis only when an objective or constraint uses them.
METRICS: dict[str, tuple[str, str]] = {
    "tiles": ("generate", "tiles of one domain"),
    "placed": ("generate", "placed tiles (the domain's tiles times the grid)"),
    "unique_shapes": ("generate", "tiles up to rotation and translation (the kernel's congruence classes)"),
    "triangles": ("generate", "triangles of the domain's tile meshes"),
    "volume_spread": ("generate", "(largest - smallest) / mean tile volume over the domain"),
    "min_tile_volume": ("generate", "smallest tile volume"),
    "max_tile_volume": ("generate", "largest tile volume"),
    "wall_thickness": (
        "thickness",
        "thinnest wall: the smallest, over the domain's tiles, thickness below which 1 % of a tile's surface "
        "lies (Assembly.wall_thickness p01; thin walls and bars, not single acute rims)",
    ),
    "min_wall": (
        "thickness",
        "smallest thickness at any triangle centroid (usually an acute rim, so it follows the meshing)",
    ),
    "interlocked": ("interlock", "1 when the free tiles cannot move with `analysis.fixed` held, else 0"),
    "sliding_margin": (
        "interlock",
        "smallest relative singular value of the contact matrix: 0 when a sliding motion exists, "
        "larger is further from sliding (the interlocking margin)",
    ),
    "max_opening": ("interlock", "largest contact opening rate of a motion (0 when no motion opens a contact)"),
    "sliding_modes": ("interlock", "independent sliding motions"),
    "free_tiles": ("interlock", "tiles not held by `analysis.fixed`"),
    "stands": ("equilibrium", "1 when weight plus live load is carried (rigid blocks, friction), else 0"),
    "load_factor": (
        "equilibrium",
        "largest factor of the live load that is carried: inf when carried at any size "
        "(rigid blocks of unlimited strength: set `analysis.strength`), 0 when the weight alone is not",
    ),
}

SAMPLERS = ("grid", "random", "sobol", "halton", "lhs", "tpe", "cmaes", "nsga2")
# Samplers whose points are fixed before the study runs (enqueued, never suggested).
FIXED_POINTS = ("grid", "sobol", "halton", "lhs")

_FUNCTIONS = {
    "abs": abs,
    "min": min,
    "max": max,
    "sqrt": math.sqrt,
    "exp": math.exp,
    "log": math.log,
    "log10": math.log10,
    "sin": math.sin,
    "cos": math.cos,
    "tan": math.tan,
    "atan2": math.atan2,
    "hypot": math.hypot,
}
# How many arguments each function takes: (least, most).
_ARITY = {
    "abs": (1, 1),
    "min": (2, 64),
    "max": (2, 64),
    "sqrt": (1, 1),
    "exp": (1, 1),
    "log": (1, 1),
    "log10": (1, 1),
    "sin": (1, 1),
    "cos": (1, 1),
    "tan": (1, 1),
    "atan2": (2, 2),
    "hypot": (2, 2),
}
_CONSTANTS = {"pi": math.pi, "inf": math.inf}


def _power(a: float, b: float) -> float:
    # Floats, so that a huge power overflows at once instead of building a huge integer.
    r = math.pow(float(a), float(b))
    return r


_BINARY = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.Pow: _power,
    ast.Mod: lambda a, b: a % b,
}
_UNARY = {ast.USub: lambda a: -a, ast.UAdd: lambda a: a}


class Expression:
    """An arithmetic expression of named values (`+ - * / ** %`, numbers, `pi`, `inf` and
    the functions abs min max sqrt exp log log10 sin cos tan atan2 hypot), parsed once and
    checked against the names it may use. Nothing else of Python is reachable."""

    def __init__(self, text: str, names: set[str] | frozenset[str], key: str) -> None:
        self.text = text
        try:
            tree = ast.parse(text.strip(), mode="eval")
        except SyntaxError as e:
            raise StudyError(key, f"cannot parse the expression {text!r}: {e.msg}") from None
        self._tree = tree.body
        self.names: set[str] = set()
        self._check(self._tree, names, key)

    def _check(self, node: ast.AST, names: set[str] | frozenset[str], key: str) -> None:
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
                raise StudyError(key, f"only numbers may appear in {self.text!r}, not {node.value!r}")
        elif isinstance(node, ast.Name):
            if node.id in _CONSTANTS:
                return
            if node.id not in names:
                known = ", ".join(sorted(names))
                raise StudyError(key, f"unknown name {node.id!r} in {self.text!r} (known: {known})")
            self.names.add(node.id)
        elif isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
            self._check(node.left, names, key)
            self._check(node.right, names, key)
        elif isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
            self._check(node.operand, names, key)
        elif isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Name) or node.func.id not in _FUNCTIONS or node.keywords:
                raise StudyError(
                    key, f"only the functions {', '.join(sorted(_FUNCTIONS))} may be called in {self.text!r}"
                )
            least, most = _ARITY[node.func.id]
            if not least <= len(node.args) <= most or any(isinstance(a, ast.Starred) for a in node.args):
                want = str(least) if least == most else f"{least} or more"
                raise StudyError(key, f"{node.func.id}() takes {want} arguments in {self.text!r}")
            for a in node.args:
                self._check(a, names, key)
        else:
            raise StudyError(key, f"{self.text!r}: only arithmetic on numbers and names is allowed")

    def __call__(self, values: dict[str, float]) -> float:
        """The value; `ValueError` (or another `ArithmeticError`) when it has none (a log of
        a negative number, an overflow, a division by zero)."""
        try:
            return float(self._eval(self._tree, values))
        except (ValueError, ArithmeticError):
            raise
        except TypeError as e:  # e.g. a complex intermediate
            raise ValueError(f"{self.text!r}: {e}") from None

    def _eval(self, node: ast.AST, values: dict[str, float]) -> float:
        if isinstance(node, ast.Constant):
            return node.value
        if isinstance(node, ast.Name):
            return _CONSTANTS[node.id] if node.id in _CONSTANTS else values[node.id]
        if isinstance(node, ast.BinOp):
            return _BINARY[type(node.op)](self._eval(node.left, values), self._eval(node.right, values))
        if isinstance(node, ast.UnaryOp):
            return _UNARY[type(node.op)](self._eval(node.operand, values))
        assert isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
        return _FUNCTIONS[node.func.id](*(self._eval(a, values) for a in node.args))


@dataclass(frozen=True)
class Variable:
    """A design variable: a range `[low, high]` (`integer`: whole numbers; `log`: sampled on a
    log scale; `step`: a grid spacing) or a list of `values`."""

    name: str
    low: float | None = None
    high: float | None = None
    integer: bool = False
    log: bool = False
    step: float | None = None
    values: tuple[float, ...] | None = None

    def grid(self) -> list[float]:
        """The values a grid study takes."""
        if self.values is not None:
            return list(self.values)
        assert self.low is not None and self.high is not None
        if self.step is None:
            if self.integer:
                return [float(v) for v in range(int(self.low), int(self.high) + 1)]
            raise StudyError(f"design.vary.{self.name}", "a grid study needs `step` or `values` for a real range")
        n = int(math.floor((self.high - self.low) / self.step + 1e-9))
        return [self.low + i * self.step for i in range(n + 1)]

    def from_unit(self, u: float) -> float:
        """The value at `u` in [0, 1) of a quasi-random point."""
        if self.values is not None:
            return self.values[min(int(u * len(self.values)), len(self.values) - 1)]
        assert self.low is not None and self.high is not None
        if self.integer:
            step = int(self.step or 1)
            count = int(self.high - self.low) // step + 1
            return float(self.low + step * min(int(u * count), count - 1))
        if self.log:
            return math.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low)))
        v = self.low + u * (self.high - self.low)
        if self.step is not None:
            v = self.low + round((v - self.low) / self.step) * self.step
        return min(v, self.high)


@dataclass(frozen=True)
class Objective:
    name: str
    direction: str  # "maximize" | "minimize"
    expression: Expression = field(compare=False)


@dataclass(frozen=True)
class Constraint:
    name: str
    low: float | None
    high: float | None
    expression: Expression = field(compare=False)

    def violation(self, value: float) -> float:
        """<= 0 when satisfied (optuna's convention), else by how much it is missed."""
        if math.isnan(value):
            return math.inf
        v = -math.inf
        if self.low is not None:
            v = max(v, self.low - value)
        if self.high is not None:
            v = max(v, value - self.high)
        return v


_KNOWN = {
    "study": {"name", "sampler", "trials", "seed", "batch", "population", "description"},
    "design": {"preset", "sites", "grid", "set", "vary"},
    "analysis": {"fixed", "single", "friction", "density", "gravity", "loads", "lateral", "strength"},
    "objectives": {"name", "metric", "expr", "direction"},
    "constraints": {"name", "metric", "expr", "min", "max"},
    "load": {"tile", "force", "point"},
    "variable": {"low", "high", "integer", "log", "step", "values"},
}
_TEMPLATE = re.compile(r"^\$\{(.*)\}$", re.S)


def _unknown(table: dict[str, Any], known: set[str], key: str) -> None:
    for k in table:
        if k not in known:
            raise StudyError(f"{key}.{k}" if key else k, f"unknown key (known: {', '.join(sorted(known))})")


def _number(value: Any, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise StudyError(key, f"expected a number, got {value!r}")
    if not math.isfinite(value):
        raise StudyError(key, f"expected a finite number, got {value!r}")
    return float(value)


def _integer(value: Any, key: str, low: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise StudyError(key, f"expected a whole number >= {low}, got {value!r}")
    return value


def _vector(value: Any, key: str) -> tuple[float, float, float]:
    if not isinstance(value, list) or len(value) != 3:
        raise StudyError(key, f"expected [x, y, z], got {value!r}")
    return tuple(_number(v, f"{key}[{i}]") for i, v in enumerate(value))  # type: ignore[return-value]


class Study:
    """A parsed, checked study: what to vary, what to compute, what to search for.

    `Study.load(path)` reads a TOML file, `Study(dict, base=folder)` a dict of the same
    shape (a `sites` template path is relative to `base`). Raises `StudyError`."""

    def __init__(self, data: dict[str, Any], *, base: str | Path | None = None, source: str = "<dict>") -> None:
        self.source = source
        self.base = Path(base) if base is not None else Path.cwd()
        self.data = copy.deepcopy(data)
        _unknown(data, {"study", "design", "analysis", "objectives", "constraints"}, "")
        self._read_study(data.get("study", {}))
        self._read_design(data.get("design"))
        self._read_analysis(data.get("analysis", {}))
        self._read_goals(data)
        if self.sampler == "cmaes" and len(self.objectives) > 1:
            raise StudyError("study.sampler", "cmaes optimises one objective; use nsga2 or tpe for several")
        if self.sampler == "cmaes" and any(v.values is not None for v in self.variables):
            raise StudyError("study.sampler", "cmaes needs ranges, not lists of `values`")
        if self.sampler == "grid":
            size = math.prod(len(v.grid()) for v in self.variables)
            self.grid_size = size
        else:
            self.grid_size = None

    @classmethod
    def load(cls, path: str | Path) -> Study:
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as e:
            raise StudyError("", f"cannot read the study file {path}: {e.strerror}") from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            raise StudyError("", f"{path}: not valid TOML: {e}") from None
        study = cls(data, base=path.parent, source=str(path))
        if "name" not in data.get("study", {}):
            study.name = path.stem
        return study

    # ------------------------------------------------------------------------------ reading

    def _read_study(self, t: Any) -> None:
        if not isinstance(t, dict):
            raise StudyError("study", "expected a table")
        _unknown(t, _KNOWN["study"], "study")
        self.name = str(t.get("name", "study"))
        self.description = str(t.get("description", ""))
        self.sampler = t.get("sampler", "tpe")
        if self.sampler not in SAMPLERS:
            raise StudyError("study.sampler", f"unknown sampler {self.sampler!r} (known: {', '.join(SAMPLERS)})")
        self.trials = _integer(t.get("trials", 32), "study.trials")
        self.seed = _integer(t.get("seed", 0), "study.seed", low=0)
        self.batch = _integer(t.get("batch", 4), "study.batch")
        self.population = _integer(t.get("population", max(self.batch, 8)), "study.population", low=2)

    def _read_design(self, t: Any) -> None:
        if not isinstance(t, dict):
            raise StudyError("design", "missing: a [design] table with `preset` or `sites`")
        _unknown(t, _KNOWN["design"], "design")
        if ("preset" in t) == ("sites" in t):
            raise StudyError("design", "give exactly one of `preset` (a preset name) or `sites` (a sites template)")
        grid = t.get("grid", [1, 1])
        if not isinstance(grid, list) or len(grid) != 2:
            raise StudyError("design.grid", f"expected [nx, ny], got {grid!r}")
        self.grid = (_integer(grid[0], "design.grid[0]"), _integer(grid[1], "design.grid[1]"))
        fixed = t.get("set", {})
        vary = t.get("vary", {})
        if not isinstance(fixed, dict):
            raise StudyError("design.set", "expected a table of parameter = value")
        if not isinstance(vary, dict) or not vary:
            raise StudyError("design.vary", "missing: a table of the variables to search")
        self.preset: str | None = None
        self.template: Any = None
        self.template_path: Path | None = None
        specs: dict[str, Any] = {}
        if "preset" in t:
            self.preset = str(t["preset"])
            try:
                spec = tessera.preset(self.preset)
            except tessera.UnknownPresetError as e:
                raise StudyError("design.preset", str(e)) from None
            specs = {p.key: p for p in spec.params}
            for k, v in fixed.items():
                if k not in specs:
                    raise StudyError(
                        f"design.set.{k}", f"{self.preset} has no parameter {k!r} (known: {', '.join(specs)})"
                    )
                value = _number(v, f"design.set.{k}")
                self._in_range(specs[k], value, f"design.set.{k}")
            for k in vary:
                if k not in specs:
                    raise StudyError(
                        f"design.vary.{k}", f"{self.preset} has no parameter {k!r} (known: {', '.join(specs)})"
                    )
                if k in fixed:
                    raise StudyError(f"design.vary.{k}", "is also in design.set: give it one place")
            self.fixed = {k: float(v) for k, v in fixed.items()}
        else:
            if fixed:
                raise StudyError("design.set", "a sites template takes its fixed values in the template itself")
            self.template_path = (self.base / str(t["sites"])).resolve()
            try:
                self.template = json.loads(self.template_path.read_text(encoding="utf-8"))
            except OSError as e:
                raise StudyError("design.sites", f"cannot read {self.template_path}: {e.strerror}") from None
            except json.JSONDecodeError as e:
                raise StudyError("design.sites", f"{self.template_path} is not JSON: {e}") from None
            self.fixed = {}
        self.variables: list[Variable] = []
        for k, v in vary.items():
            if k in METRICS:
                raise StudyError(f"design.vary.{k}", f"{k!r} is a metric's name: name the variable otherwise")
            self.variables.append(self._read_variable(k, v, specs.get(k)))
        if self.template is not None:
            names = {v.name for v in self.variables}
            used: set[str] = set()
            self._walk_template(self.template, names, used, "design.sites")
            unused = sorted(names - used)
            if unused:
                raise StudyError(f"design.vary.{unused[0]}", f"is not used by the template {self.template_path.name}")
            # The template must parse once filled (kernel errors now, not at evaluation).
            try:
                tessera.from_sites(json.dumps(self.fill({v.name: v.from_unit(0.5) for v in self.variables})))
            except (tessera.TesseraError, ValueError, ArithmeticError) as e:
                raise StudyError("design.sites", f"the template filled at mid-range does not build: {e}") from None

    def _in_range(self, spec: Any, value: float, key: str) -> None:
        if not spec.min <= value <= spec.max:
            raise StudyError(key, f"{value:g} is outside {spec.key}'s range [{spec.min:g}, {spec.max:g}]")
        if spec.integer and value != int(value):
            raise StudyError(key, f"{spec.key} is a whole number, got {value:g}")

    def _read_variable(self, name: str, v: Any, spec: Any) -> Variable:
        key = f"design.vary.{name}"
        if isinstance(v, list):
            if len(v) != 2:
                raise StudyError(key, f"expected [low, high] or a table, got {v!r}")
            v = {"low": v[0], "high": v[1]}
        if not isinstance(v, dict):
            raise StudyError(key, f"expected [low, high] or a table {{low, high, step, log, values}}, got {v!r}")
        _unknown(v, _KNOWN["variable"], key)
        integer = bool(spec.integer) if spec is not None else bool(v.get("integer", False))
        if spec is not None and "integer" in v and bool(v["integer"]) != integer:
            raise StudyError(f"{key}.integer", f"{name} is {'a whole number' if integer else 'real'} in the preset")
        if "values" in v:
            if set(v) - {"values", "integer"}:
                raise StudyError(key, "give either `values` or a range `low`, `high`")
            values = v["values"]
            if not isinstance(values, list) or not values:
                raise StudyError(f"{key}.values", "expected a non-empty list of numbers")
            out = tuple(_number(x, f"{key}.values[{i}]") for i, x in enumerate(values))
            if spec is not None:
                for i, x in enumerate(out):
                    self._in_range(spec, x, f"{key}.values[{i}]")
            return Variable(name, integer=integer, values=out)
        if "low" not in v or "high" not in v:
            raise StudyError(key, "a range needs `low` and `high`")
        low, high = _number(v["low"], f"{key}.low"), _number(v["high"], f"{key}.high")
        if not low < high:
            raise StudyError(key, f"low {low:g} must be below high {high:g}")
        if spec is not None:
            self._in_range(spec, low, f"{key}.low")
            self._in_range(spec, high, f"{key}.high")
        if integer and (low != int(low) or high != int(high)):
            raise StudyError(key, f"{name} is a whole number: give whole bounds")
        log = bool(v.get("log", False))
        if log and low <= 0:
            raise StudyError(f"{key}.log", "a log range needs low > 0")
        step = v.get("step")
        if step is not None:
            step = _number(step, f"{key}.step")
            if step <= 0:
                raise StudyError(f"{key}.step", "must be positive")
            if log:
                raise StudyError(f"{key}.step", "a log range takes no step")
            if integer and step != int(step):
                raise StudyError(f"{key}.step", f"{name} is a whole number: the step must be whole, got {step:g}")
        return Variable(name, low, high, integer, log, step)

    def _walk_template(self, node: Any, names: set[str], used: set[str], key: str) -> None:
        if isinstance(node, dict):
            for k, v in node.items():
                self._walk_template(v, names, used, f"{key}.{k}")
        elif isinstance(node, list):
            for i, v in enumerate(node):
                self._walk_template(v, names, used, f"{key}[{i}]")
        elif isinstance(node, str):
            m = _TEMPLATE.match(node)
            if m:
                used |= Expression(m.group(1), names, key).names

    def _read_analysis(self, t: Any) -> None:
        if not isinstance(t, dict):
            raise StudyError("analysis", "expected a table")
        _unknown(t, _KNOWN["analysis"], "analysis")
        fixed = t.get("fixed", "ring")
        if isinstance(fixed, list):
            if not all(isinstance(x, str) for x in fixed):
                raise StudyError("analysis.fixed", "expected tile names")
        elif fixed not in ("ring", "boundary"):
            raise StudyError("analysis.fixed", f"expected 'ring', 'boundary' or a list of tile names, got {fixed!r}")
        self.fixed_tiles = fixed
        self.single = bool(t.get("single", False))
        self.friction = _number(t.get("friction", 0.6), "analysis.friction")
        if self.friction < 0:
            raise StudyError("analysis.friction", "must be >= 0")
        self.density = _number(t.get("density", 1.0), "analysis.density")
        self.gravity = _vector(t["gravity"], "analysis.gravity") if "gravity" in t else None
        self.strength = _number(t["strength"], "analysis.strength") if "strength" in t else None
        if self.strength is not None and self.strength <= 0:
            raise StudyError("analysis.strength", "the compressive strength must be > 0 (leave it out for unlimited)")
        lateral = t.get("lateral")
        if lateral is None:
            self.lateral = None
        elif isinstance(lateral, list):
            if len(lateral) != 2:
                raise StudyError("analysis.lateral", "expected a number or [ax, ay]")
            self.lateral = (_number(lateral[0], "analysis.lateral[0]"), _number(lateral[1], "analysis.lateral[1]"))
        else:
            self.lateral = _number(lateral, "analysis.lateral")
        loads = t.get("loads", [])
        if not isinstance(loads, list):
            raise StudyError("analysis.loads", "expected a list of {tile, force[, point]}")
        self.loads: list[tuple[str, tuple[float, float, float], tuple[float, float, float] | None]] = []
        for i, load in enumerate(loads):
            key = f"analysis.loads[{i}]"
            if not isinstance(load, dict):
                raise StudyError(key, "expected {tile, force[, point]}")
            _unknown(load, _KNOWN["load"], key)
            if "tile" not in load or "force" not in load:
                raise StudyError(key, "needs `tile` (a name or 'centre') and `force`")
            point = _vector(load["point"], f"{key}.point") if "point" in load else None
            self.loads.append((str(load["tile"]), _vector(load["force"], f"{key}.force"), point))

    def _names(self) -> set[str]:
        names = set(METRICS)
        if self.preset is not None:
            names |= {p.key for p in tessera.preset(self.preset).params}
        else:
            names |= {v.name for v in self.variables}
        return names

    def _read_goals(self, data: dict[str, Any]) -> None:
        names = self._names()
        objectives = data.get("objectives")
        if not isinstance(objectives, list) or not objectives:
            raise StudyError("objectives", "missing: at least one [[objectives]] with `metric` or `expr`")
        self.objectives: list[Objective] = []
        for i, o in enumerate(objectives):
            key = f"objectives[{i}]"
            if not isinstance(o, dict):
                raise StudyError(key, "expected a table")
            _unknown(o, _KNOWN["objectives"], key)
            expr, name = self._goal(o, names, key, f"objective{i}")
            direction = o.get("direction", "maximize")
            if direction not in ("maximize", "minimize"):
                raise StudyError(f"{key}.direction", f"expected 'maximize' or 'minimize', got {direction!r}")
            self.objectives.append(Objective(name, direction, expr))
        constraints = data.get("constraints", [])
        if not isinstance(constraints, list):
            raise StudyError("constraints", "expected a list of [[constraints]]")
        self.constraints: list[Constraint] = []
        for i, c in enumerate(constraints):
            key = f"constraints[{i}]"
            if not isinstance(c, dict):
                raise StudyError(key, "expected a table")
            _unknown(c, _KNOWN["constraints"], key)
            expr, name = self._goal(c, names, key, f"constraint{i}")
            low = _number(c["min"], f"{key}.min") if "min" in c else None
            high = _number(c["max"], f"{key}.max") if "max" in c else None
            if low is None and high is None:
                raise StudyError(key, "needs `min` or `max`")
            self.constraints.append(Constraint(name, low, high, expr))
        seen: set[str] = set()
        for g in [*self.objectives, *self.constraints]:
            if g.name in seen:
                raise StudyError("objectives", f"two goals are named {g.name!r}: give one a `name`")
            seen.add(g.name)
        used = set().union(*(g.expression.names for g in [*self.objectives, *self.constraints]))
        self.analyses = {METRICS[n][0] for n in used if n in METRICS} - {"generate"}
        if "equilibrium" in self.analyses and "load_factor" in used and not (self.loads or self.lateral):
            raise StudyError("analysis.loads", "load_factor needs a live load: `loads` or `lateral`")

    def _goal(self, o: dict[str, Any], names: set[str], key: str, default: str) -> tuple[Expression, str]:
        if ("metric" in o) == ("expr" in o):
            raise StudyError(key, "give exactly one of `metric` (a metric name) or `expr` (an expression)")
        if "metric" in o:
            metric = o["metric"]
            if metric not in METRICS:
                raise StudyError(f"{key}.metric", f"unknown metric {metric!r} (known: {', '.join(METRICS)})")
            return Expression(metric, names, f"{key}.metric"), str(o.get("name", metric))
        return Expression(str(o["expr"]), names, f"{key}.expr"), str(o.get("name", default))

    # ------------------------------------------------------------------------------ using

    @property
    def directions(self) -> list[str]:
        return [o.direction for o in self.objectives]

    def fingerprint(self) -> str:
        """A hash of everything that decides a trial's result (not `trials`: a study may be
        extended; `lhs` depends on it, so it counts there)."""
        data = copy.deepcopy(self.data)
        if self.sampler != "lhs":
            data.get("study", {}).pop("trials", None)
        data.get("study", {}).pop("description", None)
        data["study"] = {**data.get("study", {}), "name": self.name}
        # The order of the variables decides the quasi-random and grid points.
        data["variable_order"] = [v.name for v in self.variables]
        if self.template is not None:
            data["template"] = self.template
        text = json.dumps(data, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def fill(self, values: dict[str, float]) -> Any:
        """The sites template with every `"${expr}"` replaced by its value."""

        def walk(node: Any) -> Any:
            if isinstance(node, dict):
                return {k: walk(v) for k, v in node.items()}
            if isinstance(node, list):
                return [walk(v) for v in node]
            if isinstance(node, str):
                m = _TEMPLATE.match(node)
                if m:
                    return Expression(m.group(1), set(values), "design.sites")(values)
            return node

        return walk(self.template)

    def grid_points(self) -> list[dict[str, float]]:
        """Every point of a grid study, in a seeded order (a study cut short still spreads)."""
        axes = [v.grid() for v in self.variables]
        points = [dict(zip([v.name for v in self.variables], p)) for p in itertools.product(*axes)]
        import random

        random.Random(self.seed).shuffle(points)
        return points

    def qmc_point(self, n: int) -> dict[str, float]:
        """Point `n` of the study's Sobol, Halton or Latin hypercube sequence (scipy.stats.qmc,
        scrambled with the seed; Sobol and Halton points do not depend on the trial count)."""
        import warnings

        from scipy.stats import qmc

        warnings.filterwarnings("ignore", message="The balance properties of Sobol", category=UserWarning)
        d = len(self.variables)
        if self.sampler == "sobol":
            engine = qmc.Sobol(d, scramble=True, seed=self.seed)
            u = engine.random(n + 1)[n]
        elif self.sampler == "halton":
            engine = qmc.Halton(d, scramble=True, seed=self.seed)
            u = engine.random(n + 1)[n]
        else:
            engine = qmc.LatinHypercube(d, seed=self.seed)
            u = engine.random(self.trials)[n]
        return {v.name: v.from_unit(float(x)) for v, x in zip(self.variables, u)}

    def params(self, values: dict[str, float]) -> dict[str, float]:
        """The preset parameters of a trial (fixed ones and the trial's values)."""
        return {**self.fixed, **values}
