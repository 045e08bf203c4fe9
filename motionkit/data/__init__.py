"""From robot motions to training data: velocity segmentation, AMP features, versioned datasets, motion file formats."""
