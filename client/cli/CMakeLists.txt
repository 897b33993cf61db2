# (cli being written)
