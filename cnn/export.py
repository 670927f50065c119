"""ONNX export that OpenCV 4.6's cv::dnn reads (opset 11).

torch 1.13 folds each batch normalisation into its convolution when it exports
an eval-mode model, and where two folded convolutions end up with equal bias
tensors it shares one initializer through `Identity` nodes; cv::dnn 4.6 cannot
parse an Identity whose input is an initializer. `drop_identities` rewrites
the graph without them (each output becomes its own initializer, or the
consumers read the Identity's input directly), which leaves only Conv, Relu,
Flatten and Gemm.
"""

import copy

import onnx
import torch
from onnx import numpy_helper


def drop_identities(model):
    graph = model.graph
    initializers = {init.name: init for init in graph.initializer}
    graph_outputs = {out.name for out in graph.output}
    rename = {}
    kept = []
    for node in graph.node:
        if node.op_type != "Identity":
            kept.append(node)
            continue
        source, target = node.input[0], node.output[0]
        if source in initializers:
            clone = numpy_helper.from_array(numpy_helper.to_array(initializers[source]), target)
            graph.initializer.append(clone)
        elif target in graph_outputs:
            kept.append(node)  # an output must keep its name; never the case for our nets
        else:
            rename[target] = rename.get(source, source)
    del graph.node[:]
    for node in kept:
        for i, name in enumerate(node.input):
            if name in rename:
                node.input[i] = rename[name]
        graph.node.append(node)
    return model


def export_onnx(net, path):
    """Writes the eval-mode branch with a dynamic batch: input `patch` (N, 1, S, S),
    output `descriptor` (N, D), not normalised."""
    net = copy.deepcopy(net).cpu().eval()
    size = net.input_size
    dummy = torch.zeros(1, 1, size, size)
    torch.onnx.export(net, dummy, path, opset_version=11, input_names=["patch"], output_names=["descriptor"],
                      dynamic_axes={"patch": {0: "batch"}, "descriptor": {0: "batch"}})
    model = drop_identities(onnx.load(path))
    onnx.checker.check_model(model)
    onnx.save(model, path)
    return sorted({node.op_type for node in model.graph.node})
