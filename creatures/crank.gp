# A crank-driven cart: a motor spins a paddle (a bar pivoted at its middle) at
# the front of the body, so its two ends take turns to push against the floor
# like the spokes of a wheel; at the back an angular spring swings a skid.
creature crank {
    bone body (0.0, 30.0) -> (60.0, 30.0)
    bone paddle (60.0, 58.0) -> (60.0, 2.0)
    bone skid (0.0, 30.0) -> (0.0, 2.0) friction 0.2
    joint hub body.end paddle.mid
    joint hip body.start skid.start limit -60.0 60.0
    # forward turns the paddle clockwise: the end on the floor pushes it backward
    motor spin hub speed 240.0 torque 200000.0
    angular kick hip angles -40.0 0.0 40.0
}

# Read every physics step: drive the paddle unless the nose has reared up, and
# swing the skid back while the paddle is on the floor, forward while it is not.
controller drive for crank {
    spin = if elevation(body) > 25.0 then 0.0 else 2.0
    kick = if contact(paddle) then -2.0 else 2.0
}

# Keep the paddle turning; every second, kick the skid back and bring it forward.
sequence roll for crank every 0.25 {
    spin.forward kick.contract nop kick.stretch
}
