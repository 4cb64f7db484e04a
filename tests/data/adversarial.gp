# Adversarial creatures for the physics checks (tests/test_world_guard.py,
# tests/test_evolve_adversarial.py): each is built to provoke a glitch.
#   aframe: the issue's creature whose best fell through the floor (a claw pin
#           and the floor contact fighting over one point);
#   lever:  a long light lever with springs far too stiff for the time step;
#   hopper: a 4 cm foot, a spring and an angular spring beyond the stable
#           stiffness and a 1e7 motor that tears its joints;
#   snake:  four short bones, stiff angular springs and four claws.
creature aframe {
    bone front (40.0, 40.0) -> (70.0, 0.0)
    bone rear (40.0, 40.0) -> (10.0, 0.0)
    joint top front.start rear.start
    spring knees front.mid rear.mid stiffness 800.0
    claw toe front.end
    claw heel rear.end
}
creature lever {
    bone arm (0.0, 10.0) -> (200.0, 10.0) mass 0.5
    bone stub (200.0, 10.0) -> (205.0, 0.0)
    bone tip (0.0, 10.0) -> (-5.0, 0.0)
    joint j1 arm.end stub.start
    joint j2 arm.start tip.start
    spring pull arm.mid stub.end stiffness 5000.0
    spring push arm.mid tip.end stiffness 5000.0
    claw a stub.end
    claw b tip.end
}
creature hopper {
    bone body (0.0, 20.0) -> (40.0, 20.0) mass 3.0
    bone leg (20.0, 20.0) -> (20.0, 0.0)
    bone foot (20.0, 0.0) -> (24.0, 0.0)
    joint hip body.mid leg.start
    joint ankle leg.end foot.start
    spring kick body.start leg.end stiffness 20000.0 damping 1.0
    angular twist ankle stiffness 1e6 damping 10.0
    motor spin hip speed 2000.0 torque 1e7
    claw grip foot.end
    claw heel leg.end
}
creature snake {
    bone s1 (0.0, 2.0) -> (20.0, 2.0)
    bone s2 (20.0, 2.0) -> (40.0, 2.0)
    bone s3 (40.0, 2.0) -> (60.0, 2.0)
    bone s4 (60.0, 2.0) -> (80.0, 2.0)
    joint a s1.end s2.start
    joint b s2.end s3.start
    joint c s3.end s4.start
    angular ta a stiffness 2e5
    angular tb b stiffness 2e5 angles -90.0 0.0 90.0
    angular tc c stiffness 2e5
    spring sp s1.mid s4.mid stiffness 3000.0
    claw c1 s1.start
    claw c2 s2.mid
    claw c3 s3.mid
    claw c4 s4.end
}

# The issue's controller: 15,450 cm in ten seconds by falling through the floor.
controller fell for aframe {
    knees = sqrt(exp(exp(-140.3 + (elevation(front) + elevation(front))) + elevation(front)) + elevation(front))
    toe = 1.44 < elevation(rear)
    heel = -134.8 > elevation(rear)
}

# Tears the hip joint 6.9 cm apart at 1.27 s, between two regular checks.
controller glitch for hopper {
    kick = 5.9894524663831135
    grip = contact(foot)
    heel = true
    twist = sin(angle(ankle))
    spin = if contact(body) then elevation(body) else -0.06
}
