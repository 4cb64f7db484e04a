# A long-legged quadruped with knees, built like a foal: a short back (60 cm)
# on legs 70 cm long, each a 35 cm thigh and a 35 cm shin joined by a knee,
# where creatures/quadruped.gp has an 80 cm back on 44 cm legs. Everything
# keeps the default density (0.01 per cm), so the legs (0.35 a bone) outweigh
# the back (0.6) almost five to one. An angular spring at each hip swings a leg
# (contract backward, stretch forward), an angular spring at each knee folds
# the shin back 60 degrees (contract) or, relaxed, presses the knee straight
# into its -90..0 limit, and a claw at each slippery foot (friction 0.3) grips.
# 9 bones, 8 joints, 12 active components.
creature longlegs {
    bone back (0.0, 70.0) -> (60.0, 70.0)
    bone fl_thigh (60.0, 70.0) -> (60.0, 35.0)
    bone fl_shin (60.0, 35.0) -> (60.0, 0.0) friction 0.3
    bone fr_thigh (60.0, 70.0) -> (60.0, 35.0)
    bone fr_shin (60.0, 35.0) -> (60.0, 0.0) friction 0.3
    bone bl_thigh (0.0, 70.0) -> (0.0, 35.0)
    bone bl_shin (0.0, 35.0) -> (0.0, 0.0) friction 0.3
    bone br_thigh (0.0, 70.0) -> (0.0, 35.0)
    bone br_shin (0.0, 35.0) -> (0.0, 0.0) friction 0.3
    joint fl_hip back.end fl_thigh.start
    joint fr_hip back.end fr_thigh.start
    joint bl_hip back.start bl_thigh.start
    joint br_hip back.start br_thigh.start
    joint fl_knee fl_thigh.end fl_shin.start limit -90.0 0.0
    joint fr_knee fr_thigh.end fr_shin.start limit -90.0 0.0
    joint bl_knee bl_thigh.end bl_shin.start limit -90.0 0.0
    joint br_knee br_thigh.end br_shin.start limit -90.0 0.0
    angular fl fl_hip angles -40.0 0.0 40.0
    angular fr fr_hip angles -40.0 0.0 40.0
    angular bl bl_hip angles -40.0 0.0 40.0
    angular br br_hip angles -40.0 0.0 40.0
    angular fl_bend fl_knee angles -60.0 10.0 10.0 stiffness 100000.0
    angular fr_bend fr_knee angles -60.0 10.0 10.0 stiffness 100000.0
    angular bl_bend bl_knee angles -60.0 10.0 10.0 stiffness 100000.0
    angular br_bend br_knee angles -60.0 10.0 10.0 stiffness 100000.0
    claw fl_foot fl_shin.end
    claw fr_foot fr_shin.end
    claw bl_foot bl_shin.end
    claw br_foot br_shin.end
}

# A trot as trees, sampled every 0.3 s: when the front-left leg is behind its
# hip, its diagonal pair (front-left, back-right) lets go, folds its knees and
# swings forward while the other pair grips with straight knees and swings
# back; otherwise the other way round. A high-stepping trot: the folded shins
# lift the feet about 14 cm, with a short moment in the air now and then.
# Measured (`gpdsl run benchmarks/creatures/longlegs.gp:trot`): 1,237.1 cm in 10 s.
controller trot for longlegs every 0.3 {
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

# The trot as a sequence, one command every 0.015 s: each half-step (28
# commands, 0.42 s) grips with the pair about to stand, lets the other pair go,
# folds the stepping pair's knees and straightens the standing pair's, swings
# the stepping pair forward and the standing pair back, then holds for sixteen
# ticks; the second half is the first with the pairs swapped.
# Measured (`gpdsl run benchmarks/creatures/longlegs.gp:stride`): 1,141.4 cm in 10 s.
sequence stride for longlegs every 0.015 {
    fr_foot.grip bl_foot.grip fl_foot.release br_foot.release fl_bend.contract
    br_bend.contract fr_bend.relax bl_bend.relax fl.stretch br.stretch fr.contract
    bl.contract nop nop nop nop nop nop nop nop nop nop nop nop nop nop nop nop
    fl_foot.grip br_foot.grip fr_foot.release bl_foot.release fr_bend.contract
    bl_bend.contract fl_bend.relax br_bend.relax fr.stretch bl.stretch fl.contract
    br.contract nop nop nop nop nop nop nop nop nop nop nop nop nop nop nop nop
}
