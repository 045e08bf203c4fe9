"""Reading motion capture: BVH parsing, skeleton mappings, the human motion record, measurements, synthetic takes."""
