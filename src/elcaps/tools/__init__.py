"""Tools outside the checking path: benchmarks against coal and MuJoCo (:mod:`.bench`), pictures (:mod:`.render`)."""
