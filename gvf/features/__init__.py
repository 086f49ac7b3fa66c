"""Binary features: tile coding of signals and the paper's ``[bias | transform | history]`` assembly."""
from gvf.features.spec import FeatureSpec, FeatureStepper, MissingSignalError, SignalRange
from gvf.features.tiles import TileCoder, asymmetric_offsets, tile_indices

__all__ = ["TileCoder", "FeatureSpec", "FeatureStepper", "SignalRange", "MissingSignalError", "asymmetric_offsets", "tile_indices"]
