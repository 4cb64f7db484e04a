"""The physical world: creatures built in pymunk, sensors, actuators, playback and scoring."""
