"""ONNX export of deployable policies, with metadata and an onnxruntime parity check."""

from locomimic.export.onnx import check_onnx_parity, env_metadata, export_onnx, export_policy, read_metadata

__all__ = ["check_onnx_parity", "env_metadata", "export_onnx", "export_policy", "read_metadata"]
