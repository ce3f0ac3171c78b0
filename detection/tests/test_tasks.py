from celery.signals import worker_ready

from detection import tasks
from detection.pipeline import warm_up_kernels


def test_a_starting_worker_compiles_the_kernels_in_the_background():
    warm_up_kernels.cache_clear()
    responses = dict(worker_ready.send(sender=None))
    thread = responses[tasks.warm_up_detection]
    assert thread.daemon and thread.name == "detection-warm-up"
    thread.join(timeout=120)
    assert not thread.is_alive()
    assert warm_up_kernels.cache_info().currsize == 1  # the first frame finds them ready
