"""The plant's side of every link: the fault grammar, the one closed loop, LCM and CAN."""
