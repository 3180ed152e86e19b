"""motus_train: the PyTorch side of motus (model, diffusion, data use, training, export, evaluation)."""
