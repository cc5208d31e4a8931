"""The Cortex-M images: processor-in-the-loop, timing, the board's parameter path and record store."""
