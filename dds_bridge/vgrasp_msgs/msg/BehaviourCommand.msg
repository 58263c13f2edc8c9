# An operator's command to a control client through dds_bridge (<robot>/behaviour_command).
# Answered on <robot>/command_result with the same request_id.
uint8 ACTION_HOLD=1          # stop walking (the step in progress finishes), command nothing further but the gaze
uint8 ACTION_RESUME=2        # return to the state HOLD left
uint8 ACTION_ABORT=3         # stop walking and end the behaviour (ABORTED)
uint64 request_id
string auth_token            # the bridge's --command-token-file, when it was started with one
uint8 action
string reason
