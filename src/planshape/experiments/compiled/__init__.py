"""The compiled path: the numba engine for the flag maze and the tables it reads."""
