"""Pure maths: rotations (one convention, named functions), poses -> six motions, Froude scaling."""
