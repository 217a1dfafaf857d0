"""Analysis and post-processing: tables, images and comparisons with measurements."""
