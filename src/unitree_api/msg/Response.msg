# The answer to a Request (unitree_sdk2 Response_): header.identity as the request's.
ResponseHeader header
string data   # JSON
int8[] binary
