"""The runs a user starts: the paper's scenario, host-in-the-loop over LCM and CAN, figures."""
