"""Reference traces from an independent multibody model, and validation against them."""
