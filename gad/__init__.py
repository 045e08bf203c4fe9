"""gad: Generative Adversarial Distillation trainer (StyleLoco) on MuJoCo."""
