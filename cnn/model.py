"""The siamese descriptor network of thesis sec. 4.3.1 (Liu et al.), in torch.

Branch (one shared branch for both patches of a pair):
  three pairs of 3x3 convolutions with c1, c2, c3 filters (thesis: 32, 64, 128),
  each convolution followed by batch normalisation and ReLU;
  dropout; a last convolution with 128 filters whose kernel covers the whole
  remaining feature map (thesis: 8x8) with batch normalisation and ReLU;
  flatten; a dense layer to the descriptor (128 or 256).

Speed (issue 6): the plain thesis branch costs ~290 M multiply-accumulates
(MACs) per 32x32 patch, two orders of magnitude above what 2 stereo pairs/s
with 2400 patches each allows on two CPU cores. The first convolution of each
pair therefore has stride 2 (`strided=True`), which shrinks the map 32 -> 16 ->
8 -> 4 (the last kernel is then 4x4 for 32x32 input, 8x8 for 64x64 input,
the thesis's size), and the widths are a parameter (shipped: 8, 16, 32).
`macs()` counts the cost of a configuration.

The descriptor is the dense layer's output, L2-normalised *outside* the ONNX
graph (in training below and in the C++ plugin), so the exported graph holds
only operators that OpenCV 4.6's cv::dnn reads (Conv, BatchNormalization,
Relu, Dropout, Flatten, Gemm).
"""

import torch
import torch.nn as nn
import torch.nn.functional as F


def conv_bn_relu(cin, cout, kernel, stride, padding):
    return [
        nn.Conv2d(cin, cout, kernel, stride=stride, padding=padding, bias=False),
        nn.BatchNorm2d(cout),
        nn.ReLU(inplace=True),
    ]


class DescriptorNet(nn.Module):
    def __init__(self, input_size=32, descriptor_size=128, widths=(8, 16, 32), strided=True,
                 final_filters=128, dropout=0.3):
        super().__init__()
        if input_size not in (32, 64):
            raise ValueError("input_size must be 32 or 64")
        self.input_size = input_size
        self.descriptor_size = descriptor_size
        self.widths = tuple(widths)
        self.strided = strided
        layers = []
        cin, side = 1, input_size
        for width in self.widths:
            stride = 2 if strided else 1
            layers += conv_bn_relu(cin, width, 3, stride, 1)
            side //= stride
            layers += conv_bn_relu(width, width, 3, 1, 1)
            cin = width
        layers.append(nn.Dropout(dropout))
        # Without striding the map stays input_size wide; the thesis then uses
        # an 8x8 kernel with stride 8 (a 4x4 grid of outputs for 32x32 input).
        kernel = side if strided else 8
        self.features = nn.Sequential(*layers)
        out_side = side // kernel
        if out_side == 1:
            # A convolution whose kernel covers the whole map is a dense layer
            # on the flattened map; as Gemm it runs ~10x faster in cv::dnn 4.6
            # than as a 4x4 Conv (measured), with the same weights.
            self.last = nn.Sequential(nn.Flatten(), nn.Linear(cin * side * side, final_filters, bias=False),
                                      nn.BatchNorm1d(final_filters), nn.ReLU(inplace=True))
        else:
            self.last = nn.Sequential(*conv_bn_relu(cin, final_filters, kernel, kernel, 0), nn.Flatten())
        self.last_macs = cin * kernel * kernel * final_filters * out_side * out_side
        self.flat_size = final_filters * out_side * out_side
        self.dense = nn.Linear(self.flat_size, descriptor_size)

    def forward(self, x):
        """Raw descriptors (not normalised) of standardised patches (N, 1, S, S)."""
        return self.dense(self.last(self.features(x)))

    def describe(self, x):
        """Unit-length descriptors: what the C++ plugin returns."""
        return F.normalize(self.forward(x), dim=1)

    def macs(self):
        """Multiply-accumulates per patch of the convolutions and the dense layer."""
        total, side = 0, self.input_size
        for module in self.features:
            if isinstance(module, nn.Conv2d):
                side = (side + 2 * module.padding[0] - module.kernel_size[0]) // module.stride[0] + 1
                total += side * side * module.in_channels * module.out_channels * module.kernel_size[0] ** 2
        return total + self.last_macs + self.flat_size * self.descriptor_size


def standardise(patches_u8):
    """uint8 (N, S, S) -> float (N, 1, S, S), zero mean and unit deviation per patch.

    Must equal cnn::standardise_patch in features/cnn_patch.cpp: mean and
    population deviation over the patch, deviation floored at 1 grey level so
    a flat patch maps to zeros instead of dividing by zero. Per-patch
    standardisation removes the AGC's gain and offset, which change with the
    scene's heat level.
    """
    x = patches_u8.float()
    mean = x.mean(dim=(1, 2), keepdim=True)
    std = x.std(dim=(1, 2), unbiased=False, keepdim=True).clamp_min(1.0)
    return ((x - mean) / std).unsqueeze(1)
