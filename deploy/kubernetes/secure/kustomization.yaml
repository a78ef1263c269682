# mocastd with TLS and bearer tokens: kubectl apply -k deploy/kubernetes/secure
# Fill secret.yaml first (or create the Secret from files, README
# "Deployment"). Needs a mocastd with --auth-tokens, --tls-cert, --tls-key
# and --tls-client-ca (mocastd --help).
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: mocast
resources:
  - ../base
  - secret.yaml
patches:
  - path: deployment-patch.yaml
