"""Export for the real robot: the ONNX graphs of one control step, deploy.json and the parity check."""
