"""`graspclip export`: a model as ONNX graphs (visual encoder, text encoder, fusion + decoder)."""

from __future__ import annotations

NAME = "export"
HELP = "Export a model to ONNX (for `graspclip predict --onnx DIR` and ONNX Runtime)."


def configure(parser) -> None:
    parser.add_argument("--model", default=None, help="model directory (default: the shipped model)")
    parser.add_argument("--out", required=True, help="directory to write the ONNX files and their config into")
    parser.add_argument("--second-look", dest="second_look", action="store_true",
                        help="also export the model's second look (its second_look.json) as second_look.onnx")


def run(args) -> int:
    from ..errors import GraspclipError

    try:
        import onnx  # noqa: F401 - torch.onnx needs it
        import onnxruntime  # noqa: F401 - every export is checked with it
    except ImportError:
        raise GraspclipError("`graspclip export` needs onnx and onnxruntime: pip install 'graspclip[onnx]'") from None
    from ..onnx.export import export_onnx
    from ..models.graspclip import GraspCLIP
    from ..models.serialization import check_saved_model

    check_saved_model(args.model)  # a bad model directory is named before the slow load
    look = None
    if args.second_look:
        from ..models.second_look import SecondLook

        look = SecondLook.from_pretrained(args.model)
    out = export_onnx(GraspCLIP.from_pretrained(args.model), args.out, look=look)
    files = "visual.onnx, text.onnx, fusion.onnx" + (", second_look.onnx" if look is not None else "")
    print(f"wrote {out} ({files}, tokenizer.json, graspclip_onnx.json); checked against PyTorch")
    return 0
