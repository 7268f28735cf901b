"""graspclip.export: a trained GraspCLIP as ONNX graphs, and a runner for them without PyTorch.

    export_onnx(model, out_dir)           # graspclip.export.onnx_export (needs torch + onnx)
    OnnxGraspModel.load(out_dir)          # graspclip.export.onnx_runtime (onnxruntime, numpy, tokenizers)

Nothing is imported here, so ``import graspclip.export.onnx_runtime`` does not load torch.
"""
