"""One module per force model, named for the method and its paper."""
