"""Green compacts: sequential deposition (:mod:`~voxsinter.packing.deposition`), its checkpoint
file (:mod:`~voxsinter.packing.checkpoint`), statistics (:mod:`~voxsinter.packing.stats`) and
agglomerate voids (:mod:`~voxsinter.packing.agglomerate`)."""
