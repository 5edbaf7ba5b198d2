"""ThermalPoint training package: network, thermal-like synthetic data, FPN augmentation,
homographic adaptation + SIFT pseudo-labels, losses, training loop and ONNX export."""
