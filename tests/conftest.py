import warp as wp

wp.config.log_level = 30
wp.config.quiet = True
