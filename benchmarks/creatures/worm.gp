# A five-segment worm without claws: five 20 cm segments in a row on the floor,
# seg1 the head (in front, at +x) to seg5 the tail, with an angular spring at
# each of the four joints between them (contract bends a joint into a dip,
# the body rising on both sides of it; stretch bends it into a hump). With no
# claw to hold on with, it moves by the friction of the segments it keeps on
# the floor while others are lifted, and by a difference in friction: a grippy
# head (1.0) and a slippery rest (0.3). Its springs are softer and far less
# damped than the defaults (30,000 and 300): against these light segments the
# default damping, 3,000, is so strong that a joint takes seconds to bend.
# 5 bones, 4 joints, 4 active components.
creature worm {
    bone seg1 (100.0, 0.0) -> (80.0, 0.0) friction 1.0
    bone seg2 (80.0, 0.0) -> (60.0, 0.0) friction 0.3
    bone seg3 (60.0, 0.0) -> (40.0, 0.0) friction 0.3
    bone seg4 (40.0, 0.0) -> (20.0, 0.0) friction 0.3
    bone seg5 (20.0, 0.0) -> (0.0, 0.0) friction 0.3
    joint j1 seg1.end seg2.start
    joint j2 seg2.end seg3.start
    joint j3 seg3.end seg4.start
    joint j4 seg4.end seg5.start
    angular a1 j1 angles -30.0 0.0 30.0 stiffness 30000.0 damping 300.0
    angular a2 j2 angles -30.0 0.0 30.0 stiffness 30000.0 damping 300.0
    angular a3 j3 angles -30.0 0.0 30.0 stiffness 30000.0 damping 300.0
    angular a4 j4 angles -30.0 0.0 30.0 stiffness 30000.0 damping 300.0
}

# A wave passed from the tail to the head, read every 0.05 s: each of the
# three front joints copies the bend its tail-side neighbour had at the last
# tick (a dip, a hump or straight), so a bend moves one joint headward per
# tick; the tail joint starts the waves: after a dip it humps, after a hump
# it straightens, and it starts a new dip once it and its neighbour are
# straight. The body ripples in alternate humps and dips that
# travel forward, and the segments set down ahead of where they were lifted.
# Measured (`gpdsl run benchmarks/creatures/worm.gp:crawl`): 464.7 cm in 10 s.
controller crawl for worm every 0.05 {
    a1 = if angle(j2) < -5.0 then -2.0 else if angle(j2) > 5.0 then 2.0 else 0.0
    a2 = if angle(j3) < -5.0 then -2.0 else if angle(j3) > 5.0 then 2.0 else 0.0
    a3 = if angle(j4) < -5.0 then -2.0 else if angle(j4) > 5.0 then 2.0 else 0.0
    a4 =
        if angle(j4) < -5.0
        then 2.0
        else
            if angle(j4) > 5.0 or angle(j3) > 5.0 or angle(j3) < -5.0 then 0.0 else -2.0
}

# A caterpillar's ripple as a sequence, one command every 0.02 s: a dip behind
# a hump starts at the tail joint and moves one joint headward every four
# commands (one pose), leaving the body straight before the next: five poses
# in 0.4 s.
# Measured (`gpdsl run benchmarks/creatures/worm.gp:wave`): 153.9 cm in 10 s.
sequence wave for worm every 0.02 {
    a1.relax a2.relax a3.stretch a4.contract a1.relax a2.stretch a3.contract a4.stretch
    a1.stretch a2.contract a3.stretch a4.relax a1.contract a2.stretch a3.relax a4.relax
    a1.relax a2.relax a3.relax a4.relax
}
