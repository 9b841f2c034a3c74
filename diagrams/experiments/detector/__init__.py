"""The socket/plug detector: its data set from the simulated D435i, its training and its evaluation."""
