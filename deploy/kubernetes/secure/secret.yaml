# The tokens file and the TLS files of mocastd, mounted read-only at
# /etc/mocast/secret. Replace every value (PEM files, the tokens file in
# the format of mocastd --auth-tokens), or create it from files:
#   kubectl -n mocast create secret generic mocastd-secret \
#     --from-file=tokens=tokens.txt --from-file=tls.crt=server.crt \
#     --from-file=tls.key=server.key --from-file=ca.crt=clients-ca.crt
apiVersion: v1
kind: Secret
metadata:
  name: mocastd-secret
  labels:
    app.kubernetes.io/name: mocastd
type: Opaque
stringData:
  tokens: "REPLACE: the tokens file of mocastd --auth-tokens"
  tls.crt: "REPLACE: the server's certificate chain (PEM)"
  tls.key: "REPLACE: the server's private key (PEM)"
  ca.crt: "REPLACE: the CA that signs client certificates (PEM)"
