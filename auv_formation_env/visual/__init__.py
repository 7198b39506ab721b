"""Visual output: frames of the environment, graph pictures and episode plots. matplotlib is
imported only inside the functions that draw."""
