"""Images: rendering spheres to voxels, stereology, SKIZ tessellation, the chunked backend and
TIFF/zarr exchange."""
