"""The haptic-device client `pdq-haptic`: device back-ends, the force law, the fixed-rate
loop, and the demo that runs it against a server it starts."""
