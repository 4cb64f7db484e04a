# A ring of six bones that rolls: a hexagon (30 cm sides, 52 cm across) of six
# bones on six free joints, with three springs across it, each between the
# middles of two opposite bones. Contracting a spring squeezes the ring along
# its line and stretching it pushes the ring out, so the springs can make the
# ring lopsided, lean it forward over its front corner and roll it to +x (the
# way a wheel rolls, clockwise). 6 bones, 6 joints, 3 active components, no
# claws; the bones keep the default mass and friction.
creature ring {
    bone b0 (-15.0, 0.0) -> (15.0, 0.0)
    bone b1 (15.0, 0.0) -> (30.0, 26.0)
    bone b2 (30.0, 26.0) -> (15.0, 52.0)
    bone b3 (15.0, 52.0) -> (-15.0, 52.0)
    bone b4 (-15.0, 52.0) -> (-30.0, 26.0)
    bone b5 (-30.0, 26.0) -> (-15.0, 0.0)
    joint j0 b0.end b1.start
    joint j1 b1.end b2.start
    joint j2 b2.end b3.start
    joint j3 b3.end b4.start
    joint j4 b4.end b5.start
    joint j5 b5.end b0.start
    spring s0 b0.mid b3.mid
    spring s1 b1.mid b4.mid
    spring s2 b2.mid b5.mid
}

# Trees read every physics step. Spring s_k runs at right angles to bone b_k,
# so elevation(b_k) says how the spring lies; a line looks the same turned
# half a turn, hence twice the angle (0.0349066 is 2 pi / 180). Each spring
# stretches, relaxes or contracts as the sine of twice (its bone's elevation +
# 70 degrees) is above 1/3, between, or below -1/3: every spring contracts
# and stretches at the same place in each half-turn, which keeps the ring
# leaning over its front corner. It keeps rolling (4,594 cm in 30 s).
# Measured (`gpdsl run benchmarks/creatures/ring.gp:roll`): 1,470.2 cm in 10 s.
controller roll for ring {
    s0 = 3.0 * sin((elevation(b0) + 70.0) * 0.0349066)
    s1 = 3.0 * sin((elevation(b1) + 70.0) * 0.0349066)
    s2 = 3.0 * sin((elevation(b2) + 70.0) * 0.0349066)
}

# The same rule played open loop, as a sequence: the springs' states that the
# trees give at six angles 30 degrees apart, one half-turn of the ring (three
# commands and a nop per angle, 0.08 s), so the ring is driven round at about
# one turn a second.
# Measured (`gpdsl run benchmarks/creatures/ring.gp:tumble`): 2,006.7 cm in 10 s.
sequence tumble for ring every 0.02 {
    s0.stretch s1.contract s2.stretch nop s0.stretch s1.contract s2.contract nop
    s0.stretch s1.stretch s2.contract nop s0.contract s1.stretch s2.contract nop
    s0.contract s1.stretch s2.stretch nop s0.contract s1.contract s2.stretch nop
}
