"""What the robot computer runs, torch-free (numpy and onnxruntime): the runtime and the arm's adapter."""
