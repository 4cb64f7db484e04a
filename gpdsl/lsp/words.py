"""What each reserved word, sensor and math function is: hover and completion text.

Said as the README says it (units: centimetres, seconds, degrees); the defaults
are those of ``gpdsl/world/build.py``, quoted here rather than imported so the
server never loads pymunk.
"""

from __future__ import annotations

from gpdsl.syntax import ast as A

__all__ = ["WORDS", "SENSOR_DOCS", "FUNCTION_DOCS", "signature"]

WORDS: dict[str, str] = {
    "creature": "`creature NAME { ... }`: a body of bones, joints, springs, claws, "
                "angular springs, motors and world settings",
    "controller": "`controller NAME for CREATURE every SECONDS { ... }`: one expression "
                  "tree per active component, read every control period",
    "sequence": "`sequence NAME for CREATURE every SECONDS { ... }`: commands "
                "`component.state` and `nop`, one op-code per tick, looping",
    "for": "the creature a controller or sequence drives",
    "every": "the control period in seconds (a controller's trees are read, a "
             "sequence's next command played, once a period; default: every physics step)",
    "bone": "`bone NAME (x, y) -> (x, y)`: a rigid segment; options `mass`, `radius`, "
            "`friction`",
    "joint": "`joint NAME bone.POINT bone.POINT`: a pivot where two bones' points "
             "coincide; option `limit LOW HIGH`",
    "spring": "`spring NAME bone.POINT bone.POINT`: an active component, a damped spring "
              "(states contract, relax, stretch; a Num tree); options `stiffness`, "
              "`damping`, `lengths`",
    "claw": "`claw NAME bone.POINT`: an active component that holds its point to the "
            "floor (states grip, release; a Bool tree: true grips)",
    "angular": "`angular NAME JOINT`: an angular spring across a joint (states contract, "
               "relax, stretch; a Num tree); options `angles`, `stiffness`, `damping`",
    "motor": "`motor NAME JOINT`: a motor turning a joint (states reverse, off, forward; "
             "a Num tree); options `speed`, `torque`",
    "mass": "a bone's mass (default: its length times 0.01 per cm)",
    "radius": "a bone's thickness in cm (default 2)",
    "friction": "a bone's friction against the floor (`floor friction F`: the floor's, "
                "default 1.0)",
    "limit": "`limit LOW HIGH`: the joint's angle range in degrees, "
             "-360 <= low < high <= 360",
    "stiffness": "a spring's force per cm (default 500) or an angular spring's torque per "
                 "radian (default 5e4)",
    "damping": "a spring's (default 20) or an angular spring's (default 3e3) damping",
    "lengths": "`lengths CONTRACTED RELAXED STRETCHED`: a spring's rest length in each "
               "state, in cm (default 0.7, 1.0, 1.3 times the drawn length)",
    "angles": "`angles CONTRACTED RELAXED STRETCHED`: an angular spring's rest angle in "
              "each state, degrees from the drawn pose (default -30, 0, 30)",
    "speed": "a motor's speed in degrees per second (default 180)",
    "torque": "a motor's largest torque (default 1e5)",
    "gravity": "`gravity G`: the world's gravity in cm/s² (default -981)",
    "floor": "`floor friction F`: the floor's friction (default 1.0)",
    "duration": "`duration SECONDS`: how long an evaluation lasts (default 10 s)",
    "if": "`if c then a else b`: Bool-if (Bool branches) or arithmetic-if (Num branches); "
          "only the taken branch is evaluated",
    "then": "the branch of `if` taken when the condition is true",
    "else": "the branch of `if` taken when the condition is false",
    "and": "Bool and Bool → Bool",
    "or": "Bool or Bool → Bool",
    "xor": "Bool xor Bool → Bool: true when exactly one is true",
    "not": "not Bool → Bool",
    "true": "the Bool constant true (a claw's tree: grip)",
    "false": "the Bool constant false (a claw's tree: release)",
    "nop": "the \"nothing\" op-code: a tick in which no component changes",
    "time": "`time : Num`, the clock: the seconds since the evaluation started "
            "(`sin(time * 6.0)` oscillates about once a second); beyond the chapter",
    "let": "`let NAME = EXPRESSION`: a shared subexpression of a controller, computed "
           "once per control tick; the statements below it use it by its NAME",
}

SENSOR_DOCS: dict[str, str] = {
    "contact": "true while the bone touches the floor",
    "angle": "the angle between the joint's two bones in degrees: bone b's heading minus "
             "bone a's, in (-180, 180]; a straight chain reads 0",
    "elevation": "the bone's heading from the floor (+x) in degrees, in (-180, 180]: "
                 "forward 0, up 90, down -90",
    "azimuth": "parses but is a type error: it needs a 3D world, and gpdsl worlds are 2D",
}

FUNCTION_DOCS: dict[str, str] = {
    "sin": "the sine of a number (radians)",
    "cos": "the cosine of a number (radians)",
    "sqrt": "protected square root: sqrt |a|",
    "log": "protected logarithm: log |a|, and log 0 = 0",
    "exp": "e to the power a, clamped to the largest float",
}


def signature(name: str) -> str | None:
    """``angle(joint) : Num`` for a sensor, ``sin(Num) : Num`` for a function."""
    if name in A.SENSOR_ARGS:
        return f"{name}({', '.join(A.SENSOR_ARGS[name])}) : {A.SENSOR_TYPES[name].value}"
    if name in FUNCTION_DOCS:
        return f"{name}(Num) : Num"
    return None
