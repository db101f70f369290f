"""The deployment artifact: a model's cost as ONNX graphs with what a robot needs to call them, and onnxruntime
running them as a planning cost backend."""
