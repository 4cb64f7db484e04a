# The character of the seed's Figure 6.1: two springs and three claws, so exactly
# twelve valid op-codes (3 x 2 springs + 2 x 3 claws). It is an inchworm drawn as
# an M: two arches, a spring across the feet of each, a claw on each of its three
# feet. Stretching a spring opens its arch, contracting closes it.
creature figure61 {
    bone rear_up (0.0, 0.0) -> (30.0, 25.0)
    bone rear_down (30.0, 25.0) -> (60.0, 0.0)
    bone front_up (60.0, 0.0) -> (90.0, 25.0)
    bone front_down (90.0, 25.0) -> (120.0, 0.0)
    joint rear_peak rear_up.end rear_down.start
    joint waist rear_down.end front_up.start
    joint front_peak front_up.end front_down.start
    spring rear rear_up.start rear_down.end lengths 40.0 55.0 70.0
    spring front front_up.start front_down.end lengths 40.0 55.0 70.0
    claw tail rear_up.start
    claw belly rear_down.end
    claw head front_down.end
}

# Inchworm steps: hold the tail and open both arches, which pushes the belly and
# the head forward; then hold the head and close them, which pulls the tail in.
sequence inch for figure61 every 0.1 {
    belly.release head.release tail.grip rear.stretch front.stretch nop nop tail.release
    belly.release head.grip rear.contract front.contract nop nop
}

# The same gait as trees, sampled every 0.5 s: a closed arch opens while the
# tail holds, an open arch closes while the head holds.
controller loop for figure61 every 0.5 {
    rear = if angle(rear_peak) < -85.0 then 2.0 else -2.0
    front = if angle(rear_peak) < -85.0 then 2.0 else -2.0
    tail = angle(rear_peak) < -85.0
    belly = false
    head = not angle(rear_peak) < -85.0
}
