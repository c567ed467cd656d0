"""Two fingers pinching an object under rolling (kind `pinching`): constrained simulation, CVODES route, plots."""
