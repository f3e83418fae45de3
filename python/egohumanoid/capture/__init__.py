"""PICO capture (XRoboToolkit): the real SDK and a simulated source behind one interface, human
recording (``egohumanoid record human``) and VR teleoperation (``egohumanoid teleop``). See docs/capture.md."""
