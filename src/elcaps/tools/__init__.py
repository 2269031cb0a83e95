"""Tools outside the checking path: benchmarks against coal and MuJoCo (:mod:`.bench` and its ``bench_*``
parts), pictures (:mod:`.render`) and the interactive viewer (:mod:`.view`)."""
