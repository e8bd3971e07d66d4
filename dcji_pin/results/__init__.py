"""Result folders: results.json and the trajectory CSV written atomically, and read back."""
