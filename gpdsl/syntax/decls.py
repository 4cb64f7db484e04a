"""Declarations: creatures, tree controllers and sequences of commands.

Shallow frozen dataclasses (the deep part of a program is its expression trees,
in :mod:`gpdsl.syntax.ast`, which re-exports everything here). Comments and
source positions ride along in fields that take no part in equality.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, ClassVar, TypeVar, Union

from gpdsl.errors import Pos

if TYPE_CHECKING:
    from gpdsl.syntax.ast import Expr

__all__ = [
    "Point", "Bone", "Joint", "Spring", "Claw", "AngularSpring", "Motor", "Setting",
    "Part", "NamedPart", "ActivePart", "Creature", "Assign", "Let", "Controller",
    "Sequence", "OpTable", "Command", "Module", "Decl", "SETTINGS", "STATES",
]

T = TypeVar("T")


# --- creatures -------------------------------------------------------------------

#: The states of each kind of active component, in op-code order (Figure 6.1).
STATES: dict[str, tuple[str, ...]] = {
    "spring": ("contract", "relax", "stretch"),
    "claw": ("grip", "release"),
    "angular": ("contract", "relax", "stretch"),
    "motor": ("reverse", "off", "forward"),
}

#: World settings a creature may declare, with their defaults (centimetre units).
SETTINGS: dict[str, float] = {
    "gravity": -981.0,  # cm/s^2, downwards
    "floor_friction": 1.0,  # friction of the floor (bones have their own)
    "duration": 10.0,  # seconds an evaluation lasts
}


@dataclass(frozen=True, slots=True)
class Point:
    """A named point of a bone: ``head.start``, ``head.mid`` or ``head.end``."""

    bone: str
    where: str  # "start" | "mid" | "end"
    pos: Pos | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True, slots=True)
class _Stmt:
    """Comments around a statement survive formatting; they never count in equality."""

    pos: Pos | None = field(default=None, compare=False, repr=False, kw_only=True)
    leading: tuple[str, ...] = field(default=(), compare=False, repr=False, kw_only=True)
    trailing: str | None = field(default=None, compare=False, repr=False, kw_only=True)


@dataclass(frozen=True, slots=True)
class Bone(_Stmt):
    """A rigid segment from ``start`` to ``end``; unset options take defaults."""

    name: str
    start: tuple[float, float]
    end: tuple[float, float]
    mass: float | None = None
    radius: float | None = None
    friction: float | None = None
    kind: ClassVar[str] = "bone"


@dataclass(frozen=True, slots=True)
class Joint(_Stmt):
    """A pivot between two bones at a point they share; ``limit`` in degrees."""

    name: str
    a: Point
    b: Point
    limit: tuple[float, float] | None = None
    kind: ClassVar[str] = "joint"


@dataclass(frozen=True, slots=True)
class Spring(_Stmt):
    """A damped spring between two bone points; three states set its rest length
    to ``lengths`` = (contracted, relaxed, stretched)."""

    name: str
    a: Point
    b: Point
    stiffness: float | None = None
    damping: float | None = None
    lengths: tuple[float, float, float] | None = None
    kind: ClassVar[str] = "spring"


@dataclass(frozen=True, slots=True)
class Claw(_Stmt):
    """A claw at a bone point: GRIPPING holds the point to the floor, RELEASED lets go."""

    name: str
    at: Point
    kind: ClassVar[str] = "claw"


@dataclass(frozen=True, slots=True)
class AngularSpring(_Stmt):
    """A damped rotary spring across a joint; three states set its rest angle
    to ``angles`` = (contracted, relaxed, stretched), degrees."""

    name: str
    joint: str
    angles: tuple[float, float, float] | None = None
    stiffness: float | None = None
    damping: float | None = None
    kind: ClassVar[str] = "angular"


@dataclass(frozen=True, slots=True)
class Motor(_Stmt):
    """A motor across a joint: reverse, off or forward at ``speed`` (degrees/s),
    with at most ``torque``."""

    name: str
    joint: str
    speed: float | None = None
    torque: float | None = None
    kind: ClassVar[str] = "motor"


@dataclass(frozen=True, slots=True)
class Setting(_Stmt):
    """A world setting of the creature: ``gravity``, ``floor_friction`` (written
    ``floor friction``) or ``duration``."""

    key: str
    value: float
    kind: ClassVar[str] = "setting"


Part = Union[Bone, Joint, Spring, Claw, AngularSpring, Motor, Setting]
#: Every part but a setting: the parts that have a name.
NamedPart = Union[Bone, Joint, Spring, Claw, AngularSpring, Motor]
ActivePart = Union[Spring, Claw, AngularSpring, Motor]


@dataclass(frozen=True, slots=True)
class _Decl(_Stmt):
    header: str | None = field(default=None, compare=False, repr=False, kw_only=True)
    closing: tuple[str, ...] = field(default=(), compare=False, repr=False, kw_only=True)


@dataclass(frozen=True, slots=True)
class Creature(_Decl):
    """A body: bones, joints, active components and world settings, in source order."""

    name: str
    body: tuple[Part, ...]

    def parts(self, kind: type[T]) -> tuple[T, ...]:
        return tuple(p for p in self.body if isinstance(p, kind))

    @property
    def active(self) -> tuple[ActivePart, ...]:
        """Active components in op-code order: springs, claws, angular springs, motors."""
        return (
            *self.parts(Spring), *self.parts(Claw),
            *self.parts(AngularSpring), *self.parts(Motor),
        )

    def setting(self, key: str) -> float:
        for p in self.body:
            if isinstance(p, Setting) and p.key == key:
                return p.value
        return SETTINGS[key]

    def opcodes(self) -> OpTable:
        return OpTable.of(self)


@dataclass(frozen=True, slots=True)
class Assign(_Stmt):
    """``component = expression``: one tree of a tree controller."""

    target: str
    expr: Expr


@dataclass(frozen=True, slots=True)
class Let(_Stmt):
    """``let name = expression``: a shared subexpression of a tree controller,
    computed once per control tick; its trees (and later lets) read it through
    :class:`~gpdsl.syntax.ast.Ref` leaves."""

    name: str
    expr: Expr


@dataclass(frozen=True, slots=True)
class Controller(_Decl):
    """Expression trees, one per active component of ``creature``. ``every`` is the
    control period in seconds (``None``: every physics step). ``lets`` are the
    shared subexpressions, in order: each may use the ones before it, and every
    tree may use all of them."""

    name: str
    creature: str
    assigns: tuple[Assign, ...]
    every: float | None = None
    lets: tuple[Let, ...] = ()

    def let(self, name: str) -> Let:
        for lt in self.lets:
            if lt.name == name:
                return lt
        raise KeyError(name)

    def tree(self, component: str) -> Expr:
        for a in self.assigns:
            if a.target == component:
                return a.expr
        raise KeyError(component)


@dataclass(frozen=True, slots=True)
class Command:
    """What one op-code does: set ``component`` to ``state``."""

    component: str
    kind: str
    state: str  # a name from STATES[kind]
    index: int  # position of state within STATES[kind]

    def __str__(self) -> str:
        return f"{self.component}.{self.state}"


@dataclass(frozen=True, slots=True)
class OpTable:
    """The valid op-codes of a creature (Figure 6.1): springs in declaration order,
    three codes each, then claws (two each), angular springs and motors (three each).

    Op-codes are 0-based here: code ``k`` is the figure's command ``k + 1``. Every
    integer outside ``range(len(table))`` is the "nothing" op-code; its canonical
    value is :attr:`nop` ``== len(table)``.
    """

    commands: tuple[Command, ...]
    #: (component, state) -> code, so resolving a command is a lookup, not a search
    _codes: dict[tuple[str, str], int] = field(
        default_factory=dict, init=False, compare=False, repr=False)

    def __post_init__(self) -> None:
        codes: dict[tuple[str, str], int] = {}
        for i, c in enumerate(self.commands):
            codes.setdefault((c.component, c.state), i)
        object.__setattr__(self, "_codes", codes)

    @classmethod
    def of(cls, creature: Creature) -> OpTable:
        cmds = []
        for part in creature.active:
            for i, state in enumerate(STATES[part.kind]):
                cmds.append(Command(part.name, part.kind, state, i))
        return cls(tuple(cmds))

    def __len__(self) -> int:
        return len(self.commands)

    @property
    def nop(self) -> int:
        return len(self.commands)

    def canonical(self, code: int) -> int:
        return code if 0 <= code < len(self.commands) else len(self.commands)

    def code(self, component: str, state: str) -> int | None:
        return self._codes.get((component, state))

    def name(self, code: int) -> str:
        return str(self.commands[code]) if 0 <= code < len(self.commands) else "nop"


@dataclass(frozen=True, slots=True)
class Sequence(_Decl):
    """A sequence of commands: op-codes played one per tick of ``every`` seconds,
    looping. Invalid codes are stored as the canonical ``table.nop``."""

    name: str
    creature: str
    table: OpTable = field(compare=False, repr=False)
    codes: tuple[int, ...] = ()
    every: float | None = None

    def __post_init__(self) -> None:
        canon = self.table.canonical
        codes = tuple(canon(int(c)) for c in self.codes)
        if codes != self.codes:
            object.__setattr__(self, "codes", codes)


Decl = Union[Creature, Controller, Sequence]


@dataclass(frozen=True, slots=True)
class Module:
    """A parsed file: its declarations in source order."""

    decls: tuple[Decl, ...]
    filename: str = field(default="<string>", compare=False, repr=False)
    source: str | None = field(default=None, compare=False, repr=False)
    closing: tuple[str, ...] = field(default=(), compare=False, repr=False)

    def creature(self, name: str) -> Creature | None:
        for d in self.decls:
            if isinstance(d, Creature) and d.name == name:
                return d
        return None

    def find(self, name: str) -> Decl | None:
        for d in self.decls:
            if d.name == name:
                return d
        return None

    @property
    def creatures(self) -> tuple[Creature, ...]:
        return tuple(d for d in self.decls if isinstance(d, Creature))

    @property
    def controllers(self) -> tuple[Controller | Sequence, ...]:
        return tuple(d for d in self.decls if isinstance(d, (Controller, Sequence)))
