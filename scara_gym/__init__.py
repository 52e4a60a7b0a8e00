"""scara-gym: a MuJoCo SCARA robot tracking a 3D path."""
