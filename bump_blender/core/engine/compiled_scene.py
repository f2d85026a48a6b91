"""A parsed scene, compiled once, asked for its state at any time T.

:class:`CompiledScene` resolves every def, checks every name, compiles every motion, and then
answers, as plain data:
- :meth:`CompiledScene.state`: the transformation list (own transforms, then each motion's) and
  visibility of every instance and array at T, and the camera's parameters;
- :meth:`CompiledScene.scope_at`: the contents of a def at T (meval/mexecute defs are rebuilt from
  their compiled templates; the others are resolved once and shared);
- :meth:`CompiledScene.frame`: the flattened frame (:mod:`.flatten`).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterator, Sequence
from typing import TYPE_CHECKING, TypeAlias, cast

import numpy as np

from ..errors import LimitError, UfoError
from ..limits import DEFAULT_LIMITS, Limits
from ..ufo import model as m
from ..ufo.template import render, render_mapped
from .execute import ExecNotAllowed, ExecPolicy, run_command
from .meval_fast import CoordinateFields, coordinate_fields
from .motion import MotionTable, Use, Visibility, evaluate_uses
from .scope import Scope, check_names, declare, resolve
from .states import CameraState, InstanceState, State, collector_paused

if TYPE_CHECKING:
    from .flatten import Frame

# offsets in rendered meval text → offsets in its template
OffsetMap: TypeAlias = Callable[[int], int]

CAMERA_TARGETS = ("-ep", "-vc", "-ud", "-va", "-fs", "-fl", "-cl")
# The lexer's word for a '$' in UFO text; in evaluated meval text it is a literal '$' (a '$$',
# or one that no field closes: semantics §19), which UFO text cannot hold.
_FIELD_OUTSIDE = "'$…$' fields are only evaluated"
_LITERAL_DOLLAR = ("a literal '$' ('$$', or a '$' that no field closes), which UFO text "
                   "cannot hold")


class CompiledScene:
    def __init__(
        self,
        scene: m.Scene,
        *,
        limits: Limits = DEFAULT_LIMITS,
        exec_policy: ExecPolicy = ExecPolicy.REFUSE,
        cwd: str | None = None,
        search_path: Sequence[str | os.PathLike[str]] | None = None,
        within: str | None = None,
    ) -> None:
        """``exec_policy``: what a mexecute reached does (:class:`.execute.ExecPolicy`): run,
        contribute nothing and be listed in :attr:`skipped_exec`, or raise
        :class:`ExecNotAllowed`. ``within``: the one folder the includes of meval and
        mexecute text may come from (an untrusted .blend's; see files.locate_include)."""
        self.scene = scene
        self.within = within
        self.limits = limits
        self.exec_policy = exec_policy
        self.search_path = search_path
        here = os.path.dirname(os.path.abspath(scene.source.filename))
        self.cwd = cwd if cwd is not None else here
        self.skipped_exec: list[m.Template] = []
        self.frame_index: int | None = None
        self._motions = MotionTable(limits.max_motion_depth)
        self.uses: dict[m.Instance, list[Use | Visibility]] = {}
        self.camera_uses: dict[str, list[Use | Visibility]] = {}
        self._scopes: dict[m.Definition, Scope] = {}
        self._dynamic_cache: dict[m.Definition | None, tuple[str, Scope]] = {}
        self._frame_cache: dict[m.Definition | None, tuple[float, Scope]] = {}
        self._fast: dict[m.Definition | None, CoordinateFields | None] = {}  # meval_fast.py
        with collector_paused():
            self.root = self._compile_scope(scene.block, None, None)
        self._check_cycles()
        self.camera_node = next(iter(self.root.cameras), None)

    # --- compilation ------------------------------------------------------------------------
    def _compile_scope(self, block: m.Block, parent: Scope | None, defn: m.Definition | None,
                       depth: int = 0) -> Scope:
        sc = declare(block, parent, defn.name if defn else None)
        if not sc.is_dynamic:
            resolve(sc)
        check_names(sc)
        for d in sc.defs.values():
            self._scopes[d] = self._compile_scope(d.block, sc, d, depth + 1)
        self._compile_motions(sc)
        return sc

    def _compile_motions(self, sc: Scope) -> None:
        for mdef in sc.motions.values():  # compile unused ones too, so their errors show
            self._motions.motion(mdef, sc)
        named = _instances_by_name(sc) if sc.moves else {}
        for st in sc.moves:
            if isinstance(st, m.Move):
                entries: list[Use | Visibility] = [self._motions.move(st, sc)]
            else:
                entries = [self._motions.use(r, sc) for r in st.components]
            if st.target.startswith("-"):
                if st.target not in CAMERA_TARGETS:
                    raise st.error(f"'{st.target}' is not a camera parameter that can move "
                                   f"({', '.join(CAMERA_TARGETS)})")
                self.camera_uses.setdefault(st.target, []).extend(entries)
                continue
            targets = named.get(st.target)
            if not targets:
                where = f"def '{sc.name}'" if sc.name else "the file"
                raise st.error(f"no instance or array named '{st.target}' in {where}")
            for inst in targets:
                self.uses.setdefault(inst, []).extend(entries)

    def _check_cycles(self) -> None:
        """A def may not instance itself, directly or through others."""
        state: dict[m.Definition, int] = {}  # 1 visiting, 2 done

        limit = self.limits.max_nesting

        def visit(d: m.Definition, sc: Scope, chain: list[m.Definition]) -> None:
            state[d] = 1
            for inst in sc.instances:
                if len(chain) > limit:  # bounded recursion; flattening would stop here anyway
                    raise LimitError(f"instances nested more than {limit} deep (max_nesting)",
                                     *inst.source.where(inst.offset))
                target = sc.lookup("defs", inst.def_name)
                if state.get(target) == 1:
                    names = " -> ".join(x.name for x in (*chain[chain.index(target):], target))
                    raise inst.error(f"def '{target.name}' instances itself: {names}")
                if state.get(target) is None:
                    visit(target, self._scopes[target], [*chain, target])
            state[d] = 2

        for d, sc in self._scopes.items():
            if d not in state:
                visit(d, sc, [d])

    # --- queries ------------------------------------------------------------------------------
    def def_scope(self, d: m.Definition) -> Scope:
        return self._scopes[d]

    def scopes(self) -> Iterator[Scope]:
        """The file's scope and every def's, each before the defs inside it, in file order."""
        stack = [self.root]
        while stack:
            sc = stack.pop()
            yield sc
            stack.extend(reversed([self._scopes[d] for d in sc.defs.values()]))

    def scope_at(self, sc: Scope, defn: m.Definition | None, T: float) -> Scope:
        """The contents of a scope at time T (a new scope per frame for meval/mexecute defs).

        Within one time each def is realized once, however often it is instanced, so a
        mexecute runs once per frame, as in 1987."""
        if not sc.is_dynamic:
            return sc
        hit = self._frame_cache.get(defn)
        if hit is not None and hit[0] == T:
            return hit[1]
        if defn not in self._fast:
            self._fast[defn] = coordinate_fields(self, sc)
        fast = self._fast[defn]
        if fast is not None:
            live = fast.scope_at(T)
            self._frame_cache[defn] = (T, live)
            return live
        texts: list[tuple[str, OffsetMap | None, str]] = []  # (text, offset map, cmd stderr)
        back: OffsetMap | None
        for tpl in sc.templates:
            text, back = render(tpl.parts, T), _offset_map(tpl, T)
            stderr = ""
            if tpl.kind == "mexecute":
                text, stderr = self._execute(tpl, text, T)
                back = None
            texts.append((text, back, stderr))
        key = "\x00".join(t[0] for t in texts)
        cached = self._dynamic_cache.get(defn)
        if cached is not None and cached[0] == key and not any(
            t.kind == "mexecute" for t in sc.templates
        ):
            self._frame_cache[defn] = (T, cached[1])
            return cached[1]
        live = self.live_scope(sc, texts, T)
        self._dynamic_cache[defn] = (key, live)
        self._frame_cache[defn] = (T, live)
        return live

    def live_scope(self, sc: Scope, texts: list[tuple[str, OffsetMap | None, str]],
                   T: float) -> Scope:
        """A dynamic scope's contents made from its templates' texts (text, offset map, the
        command's stderr), one per template: parsed, spliced in, resolved and compiled."""
        from ..ufo.parser import parse_text  # the parser imports nothing from here: no cycle

        blocks: list[list[m.Statement]] = []
        for tpl, (text, back, stderr) in zip(sc.templates, texts, strict=True):
            filename, line, column = tpl.source.where(tpl.text_offset)
            try:
                if tpl.kind == "meval":
                    assert back is not None  # a meval's text has its offset map
                    sub = parse_text(text, filename, base_dir=self.cwd,
                                     search_path=self.search_path, limits=self.limits,
                                     line=line, column=column, origin=(tpl.text, back),
                                     within=self.within)
                else:
                    sub = parse_text(text, f"{filename}:{line} (mexecute output)",
                                     base_dir=self.cwd, search_path=self.search_path,
                                     limits=self.limits, within=self.within)
            except UfoError as e:
                if tpl.kind == "meval" and e.message.startswith(_FIELD_OUTSIDE):
                    e.message = _LITERAL_DOLLAR
                    e.args = (e.message,)
                if tpl.kind == "mexecute":
                    e.message += (f"; the command's output is not UFO text"
                                  f"{'; its stderr: ' + stderr[-2000:] if stderr else ''}")
                    e.args = (e.message,)
                raise _at_frame(e, T, self.frame_index) from None
            try:
                _refuse_templates(sub.block, tpl)
            except UfoError as e:
                raise _at_frame(e, T, self.frame_index) from None
            blocks.append(sub.block.statements)
        statements: list[m.Statement] = []
        it = iter(blocks)
        for st in sc.block.statements:
            if isinstance(st, m.Template):
                statements.extend(next(it))
            else:
                statements.append(st)
        try:
            live = declare(m.Block(statements), sc.parent, sc.name)
            resolve(live)
            check_names(live)
            for d in live.defs.values():
                if d not in self._scopes:
                    self._scopes[d] = self._compile_scope(d.block, live, d)
            self._compile_motions_live(live, {id(x) for b in blocks for x in b})
        except UfoError as e:
            raise _at_frame(e, T, self.frame_index) from None
        return live

    def realize_all(self, T: float) -> None:
        """Evaluate every meval/mexecute def at T, instanced or not, in file order: the
        report's bump rewrote each one every frame (§4.2.6), and a mexecute may be there only
        for its side effect (the tutorial's renderfile)."""
        if self.root.is_dynamic:
            self.scope_at(self.root, None, T)
        for d, sc in list(self._scopes.items()):
            if sc.is_dynamic:
                self.scope_at(sc, d, T)

    def _compile_motions_live(self, live: Scope, generated: set[int]) -> None:
        """The motions of a def's contents at one time: those of its static part, and those
        the generated text holds, run under the same rules as written ones (a target must
        exist; the issue: a bump statement in generated text is never silently dropped)."""
        for st in live.moves:
            entries: list[Use | Visibility] = ([self._motions.move(st, live)]
                                               if isinstance(st, m.Move)
                       else [self._motions.use(r, live) for r in st.components])
            found = False
            for inst in live.instances:
                if inst.name == st.target:
                    self.uses[inst] = entries
                    found = True
            if id(st) not in generated or found:
                continue
            if st.target.startswith("-"):
                raise st.error(f"a motion of the camera ('{st.target}') in the text a meval or "
                               "mexecute produces is not supported: write it in the file")
            raise st.error(f"no instance or array named '{st.target}' in def "
                           f"'{live.name or 'the file'}'")

    def _execute(self, tpl: m.Template, command: str, T: float) -> tuple[str, str]:
        if self.exec_policy is ExecPolicy.SKIP:
            if tpl not in self.skipped_exec:
                self.skipped_exec.append(tpl)
            return "", ""
        if self.exec_policy is not ExecPolicy.RUN:
            raise ExecNotAllowed(
                "mexecute runs a shell command; allow it with --allow-exec "
                "(or the 'Allow mexecute' import option)", *tpl.source.where(tpl.offset))
        return run_command(tpl, command, T=T, cwd=self.cwd, timeout=self.limits.exec_timeout,
                           max_output=self.limits.max_text_bytes, frame=self.frame_index)

    def instance_state(self, inst: m.Instance, T: float) -> InstanceState:
        uses = self.uses.get(inst)
        if not uses:
            return InstanceState(inst.transforms, inst.increment, True)
        extra, visible = evaluate_uses(uses, T, self.limits.max_transforms)
        if inst.is_array:
            return InstanceState(inst.transforms, [*inst.increment, *extra], visible)
        return InstanceState([*inst.transforms, *extra], inst.increment, visible)

    def state(self, T: float) -> State:
        """Every moving instance's lists and visibility at T (static ones are as written)."""
        states = {inst: self.instance_state(inst, T) for inst in self.uses}
        return State(T, states, self.camera_state(T))

    def camera_state(self, T: float) -> CameraState | None:
        node = self.camera_node
        if node is None and not self.camera_uses:
            return None
        cs = CameraState(name=node.name if node else None, node=node)
        opts = {o.op: o.args for o in node.options} if node else {}
        for flag in ("-og", "-ps"):
            if flag in opts:
                cs.options[flag] = ()
        for flag, args in opts.items():
            if flag not in ("-ep", "-vc", "-ud", "-va", "-og", "-ps"):
                cs.options[flag] = args
        cs.eye = self._camera_point("-ep", opts.get("-ep"), T)
        cs.center = self._camera_point("-vc", opts.get("-vc"), T)
        cs.up = self._camera_point("-ud", opts.get("-ud"), T, direction=True)
        va = opts.get("-va")
        if "-va" in self.camera_uses:
            # report App. C §8: a scalar is moved by scaling; it starts at 1 if not given
            base = (va or (1.0,)) if va is None or len(va) == 1 else va
            p = self._camera_point("-va", (base[0], base[-1], 0.0), T)
            assert p is not None  # a base is given
            cs.view_angle = (p[0],) if len(base) == 1 else (p[0], p[1])
        else:
            cs.view_angle = va
        return cs

    def _camera_point(self, flag: str, base: tuple[float, ...] | None, T: float,
                      direction: bool = False) -> tuple[float, float, float] | None:
        uses = self.camera_uses.get(flag)
        if not uses:  # base: the 3 numbers of -ep, -vc or -ud
            return cast(tuple[float, float, float], tuple(base)) if base is not None else None
        from .transforms import compose  # local: keeps this module's import list short

        transforms, _ = evaluate_uses(uses, T, self.limits.max_transforms)
        mtx, _ = compose(transforms)
        p = np.array(base if base is not None else (0.0, 0.0, 0.0), dtype=float)
        with np.errstate(all="ignore"):
            q = mtx[:3, :3] @ p + (0.0 if direction else mtx[:3, 3])
        if not np.isfinite(q).all():
            raise uses[0].node.error(f"the motions of the camera's {flag} make it not finite "
                                     "(inf or NaN)")
        return (float(q[0]), float(q[1]), float(q[2]))

    def frame(self, T: float, frame_index: int | None = None,
              definition: m.Definition | None = None) -> Frame:
        """The flattened frame at T (see :mod:`.flatten`); with ``definition`` only that def's
        contents, in its own frame."""
        from .flatten import flatten

        self.frame_index = frame_index
        try:
            check_time(T, self.scene.source.filename)
            return flatten(self, T, definition)
        except UfoError as e:
            raise _at_frame(e, T, frame_index) from None

    def time_extent(self) -> tuple[float, float] | None:
        """The span of global time over which anything moves (for a default frame range)."""
        lo, hi = np.inf, -np.inf
        for uses in (*self.uses.values(), *self.camera_uses.values()):
            for u in uses:
                lo = min(lo, u.start)
                hi = max(hi, u.start + u.duration * u.repetitions)
        for sc in self._scopes.values():
            for tpl in sc.templates:
                if any(not isinstance(p, str) and p.uses_time for p in tpl.parts):
                    lo, hi = min(lo, 0.0), max(hi, 1.0)
        return None if lo == np.inf else (float(lo), float(hi))


def _refuse_templates(block: m.Block, tpl: m.Template) -> None:
    """A meval or mexecute inside the text a meval or mexecute produced is an error (the
    issue: it was dropped without a word). Running it would mean generating text from generated
    text, without end in the worst case; move, mdef and mapply in generated text are run."""
    for st in block.statements:
        if isinstance(st, m.Template):
            raise st.error(f"a {st.kind} inside the text that a {tpl.kind} produced is not run; "
                           "generated text may hold move, mdef and mapply but not meval or "
                           "mexecute")
        if isinstance(st, m.Definition):
            _refuse_templates(st.block, tpl)


def check_time(T: float, filename: str) -> None:
    """A time must be a finite number: T = initial + k·increment can overflow to inf."""
    if not math.isfinite(T):
        raise UfoError(f"time T={T} is not a finite number", filename)


def _offset_map(tpl: m.Template, T: float) -> OffsetMap:
    """Offsets in the rendered text → offsets in the template, worked out only when an error
    needs one (rendering the map every frame costs as much as evaluating the fields)."""
    found: list[OffsetMap] = []

    def back(offset: int) -> int:
        if not found:
            found.append(render_mapped(tpl.parts, tpl.spans, T)[1])
        return found[0](offset)

    return back


def _at_frame(e: UfoError, T: float, frame_index: int | None) -> UfoError:
    """Say at which frame an error happened (once; expression errors already name T)."""
    frame = f"frame {frame_index}" if frame_index is not None else None
    if "T=" not in e.message:
        tag = f"{frame}, T={T:g}" if frame else f"T={T:g}"
        e.message = f"{e.message} (at {tag})"
    elif frame and frame not in e.message:
        e.message = f"{e.message} (at {frame})"
    e.args = (e.message,)
    return e


__all__ = ["CameraState", "CompiledScene", "ExecNotAllowed", "InstanceState", "LimitError", "State"]


def _instances_by_name(sc: Scope) -> dict[str, list[m.Instance]]:
    """A scope's named instances and arrays by name, in file order (what a move or a mapply
    targets), so that n motions find their targets in O(n), not O(n²)."""
    named: dict[str, list[m.Instance]] = {}
    for inst in sc.instances:
        if inst.name is not None:
            named.setdefault(inst.name, []).append(inst)
    return named
