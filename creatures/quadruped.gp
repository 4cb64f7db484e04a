# A quadruped with knees: a back and four legs, each a thigh and a shin joined
# by a knee. An angular spring at each hip swings a leg (contract swings the
# foot backward, stretch forward), an angular spring at each knee bends it, and
# a claw at each foot grips the floor: 9 bones, 8 joints, 12 active components.
# As in walker.gp the left and right legs of a pair are drawn on top of each
# other (they never collide) and the feet are slippery (friction 0.3): the claws
# do the gripping.
#
# The knees bend only backward (the shin folds behind the thigh, as a person's
# does): each knee joint is limited to -90..0 degrees from the straight drawn
# leg. Its spring's relaxed angle, +10, presses the knee into that limit, so a
# relaxed knee is locked straight and carries the body; contracting it folds
# the shin 45 degrees back, which lifts the foot. The legs are drawn heavier
# than the default density (0.4 thigh, 0.3 shin, 2.0 back): the stiffest
# spring the time step integrates grows with the bones' moments, and a knee
# needs a stiffer spring (100,000) than the hip's default to hold the weight
# and the hip's push.
creature quadruped {
    bone back (0.0, 44.0) -> (80.0, 44.0) mass 2.0
    bone fl_thigh (80.0, 44.0) -> (80.0, 22.0) mass 0.4
    bone fl_shin (80.0, 22.0) -> (80.0, 0.0) mass 0.3 friction 0.3
    bone fr_thigh (80.0, 44.0) -> (80.0, 22.0) mass 0.4
    bone fr_shin (80.0, 22.0) -> (80.0, 0.0) mass 0.3 friction 0.3
    bone bl_thigh (0.0, 44.0) -> (0.0, 22.0) mass 0.4
    bone bl_shin (0.0, 22.0) -> (0.0, 0.0) mass 0.3 friction 0.3
    bone br_thigh (0.0, 44.0) -> (0.0, 22.0) mass 0.4
    bone br_shin (0.0, 22.0) -> (0.0, 0.0) mass 0.3 friction 0.3
    joint fl_hip back.end fl_thigh.start
    joint fr_hip back.end fr_thigh.start
    joint bl_hip back.start bl_thigh.start
    joint br_hip back.start br_thigh.start
    joint fl_knee fl_thigh.end fl_shin.start limit -90.0 0.0
    joint fr_knee fr_thigh.end fr_shin.start limit -90.0 0.0
    joint bl_knee bl_thigh.end bl_shin.start limit -90.0 0.0
    joint br_knee br_thigh.end br_shin.start limit -90.0 0.0
    # contract swings a foot backward, stretch swings it forward
    angular fl fl_hip angles -50.0 0.0 50.0
    angular fr fr_hip angles -50.0 0.0 50.0
    angular bl bl_hip angles -50.0 0.0 50.0
    angular br br_hip angles -50.0 0.0 50.0
    # contract folds the shin back (foot up); relax (and stretch) lock it straight
    angular fl_bend fl_knee angles -45.0 10.0 10.0 stiffness 100000.0
    angular fr_bend fr_knee angles -45.0 10.0 10.0 stiffness 100000.0
    angular bl_bend bl_knee angles -45.0 10.0 10.0 stiffness 100000.0
    angular br_bend br_knee angles -45.0 10.0 10.0 stiffness 100000.0
    claw fl_foot fl_shin.end
    claw fr_foot fr_shin.end
    claw bl_foot bl_shin.end
    claw br_foot br_shin.end
}

# A trot as trees, sampled every 0.3 s (walker.gp's trot, with knees). When the
# front-left leg is behind its hip (angle(fl_hip) below -90; -90 is the leg
# hanging straight down, as drawn), its diagonal pair (front-left, back-right) lets go, folds its
# knees and swings forward, stepping over the floor, while the other pair
# (front-right, back-left) grips with straight knees and swings back, pushing
# the body forward; otherwise the other way round. Every tick flips the pairs,
# so a stride (both half-steps) takes 0.6 s.
# Measured (`gpdsl run creatures/quadruped.gp:trot`): 1,370.3 cm in 10 s, no
# physics check failing. In the GIF: a level back, diagonal pairs alternating,
# each swinging foot lifted about 4 to 5 cm by its folded knee.
controller trot for quadruped every 0.3 {
    fl = if angle(fl_hip) < -90.0 then 2.0 else -2.0
    br = if angle(fl_hip) < -90.0 then 2.0 else -2.0
    fr = if angle(fl_hip) < -90.0 then -2.0 else 2.0
    bl = if angle(fl_hip) < -90.0 then -2.0 else 2.0
    fl_bend = if angle(fl_hip) < -90.0 then -2.0 else 0.0
    br_bend = if angle(fl_hip) < -90.0 then -2.0 else 0.0
    fr_bend = if angle(fl_hip) < -90.0 then 0.0 else -2.0
    bl_bend = if angle(fl_hip) < -90.0 then 0.0 else -2.0
    fl_foot = angle(fl_hip) >= -90.0
    br_foot = angle(fl_hip) >= -90.0
    fr_foot = angle(fl_hip) < -90.0
    bl_foot = angle(fl_hip) < -90.0
}

# The same trot as a sequence of commands, one every 0.01 s: each half-step
# (24 ticks, 0.24 s) first sets the pair about to stand down (its claws grip
# as they land), lets the other pair's claws go, straightens the standing
# pair's knees and folds the stepping pair's, swings the standing pair back and
# the stepping pair forward, then holds for twelve ticks while the legs swing.
# Measured (`gpdsl run creatures/quadruped.gp:amble`): 1,198.5 cm in 10 s, no
# physics check failing; in the GIF the same level trot as `trot`, a little
# quicker, the swinging feet lifted about 4 cm.
sequence amble for quadruped every 0.01 {
    fr_foot.grip bl_foot.grip fl_foot.release br_foot.release fr_bend.relax
    bl_bend.relax fl_bend.contract br_bend.contract fr.contract bl.contract fl.stretch
    br.stretch nop nop nop nop nop nop nop nop nop nop nop nop fl_foot.grip br_foot.grip
    fr_foot.release bl_foot.release fl_bend.relax br_bend.relax fr_bend.contract
    bl_bend.contract fl.contract br.contract fr.stretch bl.stretch nop nop nop nop nop
    nop nop nop nop nop nop nop
}
