"""MuJoCo model of the 12-joint legs and the closed walking loop (thesis figure 4.8)."""
