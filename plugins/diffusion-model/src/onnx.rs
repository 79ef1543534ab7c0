//! Reading the released ONNX graphs (stub until implemented).
