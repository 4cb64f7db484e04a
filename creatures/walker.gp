# A four-legged walker: a rigid back and four stiff legs, each swung at the hip
# by an angular spring, with a claw at each foot. In 2D the left and right legs
# of a pair are drawn on top of each other; they never collide (one creature,
# one collision group). The feet are slippery: the claws do the gripping.
creature walker {
    bone back (0.0, 32.0) -> (80.0, 32.0)
    bone front_left (80.0, 32.0) -> (80.0, 0.0) friction 0.3
    bone front_right (80.0, 32.0) -> (80.0, 0.0) friction 0.3
    bone back_left (0.0, 32.0) -> (0.0, 0.0) friction 0.3
    bone back_right (0.0, 32.0) -> (0.0, 0.0) friction 0.3
    joint fl_hip back.end front_left.start
    joint fr_hip back.end front_right.start
    joint bl_hip back.start back_left.start
    joint br_hip back.start back_right.start
    # contract swings a foot backward, stretch swings it forward
    angular fl fl_hip
    angular fr fr_hip
    angular bl bl_hip
    angular br br_hip
    claw fl_foot front_left.end
    claw fr_foot front_right.end
    claw bl_foot back_left.end
    claw br_foot back_right.end
}

# A trot as trees, sampled every 0.4 s: when the front-left leg is behind its
# hip, its diagonal pair swings forward with its feet loose while the other pair
# grips and swings back (the power stroke); otherwise the other way round.
controller trot for walker every 0.4 {
    fl = if angle(fl_hip) < -90.0 then 2.0 else -2.0
    br = if angle(fl_hip) < -90.0 then 2.0 else -2.0
    fr = if angle(fl_hip) < -90.0 then -2.0 else 2.0
    bl = if angle(fl_hip) < -90.0 then -2.0 else 2.0
    fl_foot = angle(fl_hip) >= -90.0
    br_foot = angle(fl_hip) >= -90.0
    fr_foot = angle(fl_hip) < -90.0
    bl_foot = angle(fl_hip) < -90.0
}

# The same trot as a sequence of commands: one diagonal pair grips and swings
# back while the other lets go and swings forward, then the other way round.
sequence march for walker every 0.05 {
    fr_foot.release bl_foot.release fl_foot.grip br_foot.grip fl.contract br.contract
    fr.stretch bl.stretch fl_foot.release br_foot.release fr_foot.grip bl_foot.grip
    fl.stretch br.stretch fr.contract bl.contract
}

# The trot again, timed by the clock instead of read from a hip (`time`, the
# seconds since the start, is gpdsl's terminal beyond the chapter): every 0.1 s
# the sign of one wave, about one stride a second, picks which diagonal pair
# grips and swings back. 776.1 cm in ten seconds, beyond `trot`'s 680.4.
controller pace for walker every 0.1 {
    fl = if sin(time * 6.0) > 0.0 then 2.0 else -2.0
    br = if sin(time * 6.0) > 0.0 then 2.0 else -2.0
    fr = if sin(time * 6.0) > 0.0 then -2.0 else 2.0
    bl = if sin(time * 6.0) > 0.0 then -2.0 else 2.0
    fl_foot = sin(time * 6.0) <= 0.0
    br_foot = sin(time * 6.0) <= 0.0
    fr_foot = sin(time * 6.0) > 0.0
    bl_foot = sin(time * 6.0) > 0.0
}

# A bound, the best hand-written walker: the front legs swing together, then the
# back legs, read from the front left hip every 0.2 s (the trot reads it every
# 0.4 s and pairs the legs diagonally), its one condition named once with a
# let. 1,042.2 cm in ten seconds.
controller bound for walker every 0.2 {
    let behind = angle(fl_hip) < -90.0
    fl = if behind then 2.0 else -2.0
    fr = if behind then 2.0 else -2.0
    bl = if behind then -2.0 else 2.0
    br = if behind then -2.0 else 2.0
    fl_foot = not behind
    fr_foot = not behind
    bl_foot = behind
    br_foot = behind
}
