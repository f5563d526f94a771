"""The Teensy emulator: the real firmware core (C ABI) on a pty, driving the sim plant."""
