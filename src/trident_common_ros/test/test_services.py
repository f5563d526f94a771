"""call_idempotent over DDS: a request whose reply never comes is sent again."""
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.task import Future
from std_srvs.srv import SetBool

from trident_common_ros.services import call_idempotent, executor_spinner


def lossy_service(make_node, executor, answered_from: int):
    """A SetBool server that never answers copies before ``answered_from`` (0: none at all).

    A copy left unanswered stands for one whose reply Fast DDS dropped. Returns the client,
    the spinner and the list of requests the server saw.
    """
    server, caller = make_node('lossy_server'), make_node('caller')
    executor.add_node(server)
    executor.add_node(caller)
    seen, never = [], Future()

    async def on_request(request, response):
        seen.append(request.data)
        if not answered_from or len(seen) < answered_from:
            await never
        response.success, response.message = True, f'copy {len(seen)}'
        return response

    server.create_service(SetBool, 'switch', on_request, callback_group=ReentrantCallbackGroup())
    client = caller.create_client(SetBool, 'switch')
    spin_until = executor_spinner(executor)
    assert spin_until(client.service_is_ready, 10.0)
    return client, spin_until, seen


def test_a_lost_reply_is_answered_by_the_repeat(make_node, executor):
    client, spin_until, seen = lossy_service(make_node, executor, answered_from=2)
    reply = call_idempotent(client, SetBool.Request(data=True), spin_until, timeout=20.0,
                            first_attempt=0.5)
    assert reply is not None and reply.message == 'copy 2'
    assert seen == [True, True]


def test_no_reply_at_all_gives_none_after_the_timeout(make_node, executor):
    client, spin_until, seen = lossy_service(make_node, executor, answered_from=0)
    # attempts of 0.3 s, 0.6 s and the 0.6 s left: three copies (two if the test is starved)
    assert call_idempotent(client, SetBool.Request(data=False), spin_until, timeout=1.5,
                           first_attempt=0.3) is None
    assert spin_until(lambda: len(seen) >= 2, 5.0), seen
